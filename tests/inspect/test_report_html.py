"""report.html's links without a browser (tests/inspect/test_report_browser.py opens it in
one): names are percent-encoded in URLs, escaped in text, and --self-contained embeds."""

import base64
import re

from eyehand.inspect.report import output_href, write_html


def _doc(path):
    entry = {"path": path, "status": "ok", "layout": "wall", "grid": {"rows": 1, "cols": 1}, "tiles": []}
    return {"eyehand_version": "x", "summary": {"images": 1, "failed": 0, "tiles": 0, "replace": 0},
            "images": [entry]}


def test_every_special_character_is_percent_encoded():
    # By hand from RFC 3986: space 0x20, '#' 0x23, '?' 0x3F, '%' 0x25, '&' 0x26, '<' 0x3C,
    # '>' 0x3E, '"' 0x22, "'" 0x27; 'é' is UTF-8 C3 A9.
    href = output_href("annotated", "a #?%&<>\"' é", ".jpg")
    assert href == "annotated/a%20%23%3F%25%26%3C%3E%22%27%20%C3%A9.jpg"


def test_links_and_text(tmp_path):
    name = "photos/wall #1 & <b>.jpg"
    write_html(tmp_path / "report.html", _doc(name), {name: "wall #1 & <b>"})
    page = (tmp_path / "report.html").read_text()
    hrefs = re.findall(r"(?:href|src)='([^']*)'", page)
    assert "annotated/wall%20%231%20%26%20%3Cb%3E.jpg" in hrefs
    assert "masks/wall%20%231%20%26%20%3Cb%3E.png" in hrefs
    assert "wall #1 &amp; &lt;b&gt;.jpg" in page and "<b>" not in page


def test_self_contained_embeds_the_thumbnail_and_falls_back_to_a_link(tmp_path):
    (tmp_path / "annotated").mkdir()
    jpeg = b"\xff\xd8\xff\xd9"
    (tmp_path / "annotated" / "a.jpg").write_bytes(jpeg)
    doc = _doc("a.jpg")
    doc["images"].append(dict(doc["images"][0], path="b.jpg"))
    write_html(tmp_path / "report.html", doc, {"a.jpg": "a", "b.jpg": "b"}, self_contained=True)
    srcs = re.findall(r"src='([^']*)'", (tmp_path / "report.html").read_text())
    assert srcs == ["data:image/jpeg;base64," + base64.b64encode(jpeg).decode(), "annotated/b.jpg"]

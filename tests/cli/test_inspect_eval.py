"""Tests for ``inspect eval`` on small synthetic folders, with the shipped learned detector."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyehand.cli.inspect import main


def _folder(root: Path, n: int = 4) -> Path:
    (root / "images").mkdir(parents=True)
    (root / "masks").mkdir()
    rng = np.random.default_rng(0)
    for i in range(n):
        image = rng.integers(150, 200, (48, 64), dtype=np.uint8)
        mask = np.zeros((48, 64), np.uint8)
        cv2.line(mask, (4, 5 + 3 * i), (60, 40 - 3 * i), 255, 2)
        image[mask > 0] = 40
        cv2.imwrite(str(root / "images" / f"s{i}.png"), image)
        cv2.imwrite(str(root / "masks" / f"s{i}.png"), mask)
    return root


def _run(capsys, *argv) -> tuple[int, dict | str]:
    code = main(["eval", *map(str, argv)])
    out = capsys.readouterr().out
    return code, (json.loads(out) if "--json" in argv and out else out)


def test_bad_inputs_named_and_rest_evaluated(tmp_path, capsys):
    root = _folder(tmp_path / "d")
    cv2.imwrite(str(root / "images" / "nomask.png"), np.zeros((48, 64), np.uint8))
    cv2.imwrite(str(root / "images" / "small.png"), np.zeros((48, 64), np.uint8))
    cv2.imwrite(str(root / "masks" / "small.png"), np.zeros((24, 64), np.uint8))
    good = (root / "images" / "s0.png").read_bytes()
    (root / "images" / "s0.png").write_bytes(good[: len(good) // 2])      # corrupt data
    code, summary = _run(capsys, root, "--out", tmp_path / "o", "--json")
    assert code == 0
    problems = {p["name"]: p["kind"] for p in summary["dataset"]["problems"]}
    assert problems == {"images/nomask.png": "no_mask", "masks/small.png": "size_mismatch"}
    assert [e["name"] for e in summary["errors"]] == ["s0"]
    assert summary["n_evaluated"] == 3 and "ods_f1" in summary["pixel"]
    html = (tmp_path / "o" / "index.html").read_text()
    assert "nomask.png" in html and "small.png" in html and "s0" in html


def test_empty_folder_is_reported_with_exit_2(tmp_path, capsys):
    (tmp_path / "e" / "images").mkdir(parents=True)
    (tmp_path / "e" / "masks").mkdir()
    code, summary = _run(capsys, tmp_path / "e", "--out", tmp_path / "o", "--json")
    assert code == 2
    assert [p["kind"] for p in summary["dataset"]["problems"]] == ["empty"]


def _exit_code(argv) -> int:
    # argparse-level errors raise SystemExit(2); ours return 2. Both are usage errors.
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_usage_errors_name_the_input(tmp_path, capsys):
    assert main(["eval", str(tmp_path / "missing")]) == 2
    assert "missing" in capsys.readouterr().err
    root = _folder(tmp_path / "d", n=1)
    assert main(["eval", str(root), "--scheduler", "tcp://x:1"]) == 2
    assert "--engine dask" in capsys.readouterr().err
    assert _exit_code(["eval", str(root), "--workers", "0"]) == 2
    assert main(["eval", str(root), "--tolerance", "-1"]) == 2


def test_rerun_resumes_and_keeps_summary(tmp_path, capsys):
    root = _folder(tmp_path / "d", n=5)
    out = tmp_path / "o"
    code, partial = _run(capsys, root, "--out", out, "--limit", "2", "--json", "--no-gallery")
    assert code == 0 and partial["timing"]["computed"] == 2
    code, full = _run(capsys, root, "--out", out, "--json", "--no-gallery")
    assert (full["timing"]["computed"], full["timing"]["resumed"]) == (3, 2)
    code, fresh = _run(capsys, root, "--out", tmp_path / "fresh", "--json", "--no-gallery")
    assert full["pixel"] == fresh["pixel"]
    assert len((out / "results.jsonl").read_text().splitlines()) == 5


def test_human_output_and_gallery(tmp_path, capsys):
    root = _folder(tmp_path / "d", n=2)
    code, text = _run(capsys, root, "--out", tmp_path / "o")
    assert code == 0 and "ODS F1" in text and "index.html" in text
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    for entry in summary["gallery"]["false_negatives"] + summary["gallery"]["false_positives"]:
        assert (tmp_path / "o" / entry["file"]).is_file()


@pytest.mark.slow
def test_dask_engine_matches_local(tmp_path, capsys):
    root = _folder(tmp_path / "d", n=3)
    _, local = _run(capsys, root, "--out", tmp_path / "l", "--json", "--no-gallery")
    code, dask = _run(capsys, root, "--out", tmp_path / "k", "--json", "--no-gallery",
                      "--engine", "dask", "--workers", "1")
    assert code == 0 and dask["pixel"] == local["pixel"]
    assert dask["timing"]["engine"] == "dask"

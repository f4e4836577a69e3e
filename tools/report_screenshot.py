"""Screenshot of report.html in headless Chromium, for docs/images/report_screenshot.png.

    python tools/report_screenshot.py [--out docs/images/report_screenshot.png]

Runs ``inspect run --self-contained`` on copies of the bundled samples in a temporary folder and photographs the
top of the page in Debian's chromium (``bash .ci/setup-browser.sh``) driven by Playwright,
with the same launch flags as tests/inspect/test_report_browser.py.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

from eyehand.cli.inspect import main as inspect_main
from eyehand.cli.inspect import sample_paths

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--out", default="docs/images/report_screenshot.png", help="PNG to write")
    ap.add_argument("--width", type=int, default=1280, help="viewport width in px (default 1280)")
    ap.add_argument("--height", type=int, default=1000, help="viewport height in px (default 1000)")
    args = ap.parse_args(argv)
    out = os.path.abspath(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        # Relative paths from a neutral folder, so the page shows no machine's paths.
        (Path(tmp) / "photos").mkdir()
        for p in sample_paths():
            shutil.copy(p, Path(tmp) / "photos")
        os.chdir(tmp)
        code = inspect_main(["run", "photos", "--out", tmp, "--quiet", "--self-contained"])
        if code not in (0, 1):
            print(f"report_screenshot: inspect run exited {code}", file=sys.stderr)
            return 1
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                str(Path(tmp) / "profile"), executable_path=CHROMIUM, headless=True, args=ARGS,
                viewport={"width": args.width, "height": args.height})
            page = context.new_page()
            page.goto((Path(tmp) / "exp" / "report.html").as_uri(), wait_until="load")
            page.screenshot(path=out)
            context.close()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

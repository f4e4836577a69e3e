"""Draw every hand annotation back onto its photo, to check it by eye.

    PYTHONPATH=src python tools/draw_real_walls.py DIR [--stem STEM ...]

DIR holds ``images/`` and ``truth/<stem>.json`` (see ``eyehand.datasets.lattice_truth``).
Writes ``DIR/check/<stem>.jpg``: every truth cell outlined on the grout centre lines (green
sound, red cracked, orange broken, yellow ambiguous, blue occluded) and ignore polygons in
grey. Exit 0 when every annotation drew, 3 when any could not be read (one line each on
stderr), 2 on a usage error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from eyehand.datasets.lattice_truth import TruthError, load_truth

COLOURS = {  # BGR
    "sound": (60, 200, 60),
    "cracked": (40, 40, 235),
    "broken": (0, 140, 255),
    "ambiguous": (0, 230, 230),
    "occluded": (235, 120, 30),
}
IGNORE = (150, 150, 150)


def draw(image: np.ndarray, truth) -> np.ndarray:
    """A copy of ``image`` with the truth's cells and ignore polygons drawn on it."""
    out = image.copy()
    lw = max(1, round(max(image.shape[:2]) / 900))
    for poly in truth.ignore:
        cv2.polylines(out, [np.round(poly).astype(np.int32)], True, IGNORE, lw, cv2.LINE_AA)
    # Sound cells first so a labelled cell's outline is drawn over its neighbours'.
    cells = sorted(truth.cells(), key=lambda c: c.label != "sound")
    for cell in cells:
        pts = np.round(cell.corners * 4).astype(np.int32)  # 2 bits of sub-pixel precision
        cv2.polylines(out, [pts], True, COLOURS[cell.label], lw, cv2.LINE_AA, shift=2)
    for k, b in enumerate(truth.blocks):
        x, y = b.quad[0]
        cv2.putText(out, f"b{k} {b.rows}x{b.cols} {b.bond}", (int(x) + 4, int(y) + 14 * lw),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45 * lw, (255, 0, 255), lw, cv2.LINE_AA)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("dir", type=Path, help="folder with images/ and truth/<stem>.json")
    ap.add_argument("--stem", action="append", default=[], help="draw only this stem (repeatable)")
    args = ap.parse_args(argv)
    truth_dir = args.dir / "truth"
    if not truth_dir.is_dir():
        ap.error(f"{truth_dir}: no truth/ folder")
    paths = sorted(truth_dir.glob("*.json"))
    if args.stem:
        paths = [p for p in paths if p.stem in set(args.stem)]
    if not paths:
        ap.error(f"{truth_dir}: no annotations to draw")
    (args.dir / "check").mkdir(exist_ok=True)
    failed = 0
    for path in paths:
        try:
            truth = load_truth(path)
        except TruthError as exc:
            print(f"draw_real_walls: {exc}", file=sys.stderr)
            failed += 1
            continue
        image = cv2.imread(str(args.dir / "images" / truth.image), cv2.IMREAD_COLOR)
        if image is None:
            print(f"draw_real_walls: {path}: cannot read image {truth.image!r}", file=sys.stderr)
            failed += 1
            continue
        cv2.imwrite(str(args.dir / "check" / f"{path.stem}.jpg"), draw(image, truth),
                    [cv2.IMWRITE_JPEG_QUALITY, 92])
    return 3 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

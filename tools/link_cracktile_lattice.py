"""Build an evaluation folder for the cracked-tile lattice benchmark.

    python tools/link_cracktile_lattice.py --out DIR [--images /work/shared/datasets/cracktile_real/images]

DIR/images/<stem>.png are symlinks to the shared photos (never copied into the repo) and
DIR/truth/<stem>.json copies of bench/cracktile_lattice/truth/. Exit 2 with one line when the
photo folder or a photo is missing. Prints the benchmark's counts (images, blocks, cells per label).
"""

from __future__ import annotations

import argparse
import shutil
from collections import Counter
from pathlib import Path

from eyehand.datasets.lattice_truth import load_truth

TRUTH = Path(__file__).resolve().parents[1] / "bench" / "cracktile_lattice" / "truth"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, required=True, help="folder to create or refresh (images/ and truth/)")
    ap.add_argument("--images", type=Path, default=Path("/work/shared/datasets/cracktile_real/images"),
                    help="folder holding the cracktile_real photos <stem>.png")
    a = ap.parse_args(argv)
    if not a.images.is_dir():
        ap.error(f"{a.images}: no such photo folder")
    truths = sorted(TRUTH.glob("*.json"))
    missing = [p.stem for p in truths if not (a.images / f"{p.stem}.png").is_file()]
    if missing:
        ap.error(f"{a.images}: photos missing for {', '.join(missing)}")
    (a.out / "images").mkdir(parents=True, exist_ok=True)
    (a.out / "truth").mkdir(exist_ok=True)
    for old in list((a.out / "images").glob("*.png")) + list((a.out / "truth").glob("*.json")):
        old.unlink()  # a refresh drops annotations removed since the last run
    for p in truths:
        (a.out / "images" / f"{p.stem}.png").symlink_to((a.images / f"{p.stem}.png").resolve())
        shutil.copyfile(p, a.out / "truth" / p.name)
    labels, blocks = Counter(), 0
    for p in truths:
        t = load_truth(p)
        blocks += len(t.blocks)
        labels.update(c.label for c in t.cells())
    counts = ", ".join(f"{n} {name}" for name, n in sorted(labels.items()))
    print(f"{a.out}: {len(truths)} images linked, {blocks} blocks, {sum(labels.values())} cells ({counts})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

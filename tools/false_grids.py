"""How often the lattice finder sees a tile grid where there is none.

    python tools/false_grids.py [--datasets ../shared/datasets]

The shared crack datasets are close-ups of one surface (no grout grid); every lattice
``find_grid`` returns on them is a false one, which ``--layout auto`` would then inspect
tile by tile. Prints, per dataset, how many images got a lattice.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import cv2

from eyehand.inspect.grid import GridNotFound, find_grid

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--datasets", type=Path, default=ROOT.parent / "shared" / "datasets")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    for folder in sorted(p for p in args.datasets.iterdir() if (p / "images").is_dir()):
        found = total = 0
        for path in sorted((folder / "images").iterdir()):
            gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
            if gray is None:
                continue
            total += 1
            try:
                find_grid(gray)
                found += 1
            except GridNotFound:
                pass
        print(f"{folder.name}: {found} of {total} images given a (false) lattice")


if __name__ == "__main__":
    main()

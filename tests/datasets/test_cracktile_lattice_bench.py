"""The committed cracked-tile lattice annotations (bench/cracktile_lattice/truth) are well formed.

The photos are not in the repo; these checks read only the JSONs, so they run everywhere.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from eyehand.datasets.lattice_truth import CELL_LISTS, SCHEMA_VERSION, load_truth

TRUTH = Path(__file__).resolve().parents[2] / "bench" / "cracktile_lattice" / "truth"
PATHS = sorted(TRUTH.glob("*.json"))


def test_the_bench_has_annotations():
    assert len(PATHS) >= 30


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_annotation_is_well_formed(path):
    raw = json.loads(path.read_text(encoding="utf-8"))
    assert raw["schema_version"] == SCHEMA_VERSION
    assert raw["image"] == f"{path.stem}.png" and raw["image_size"] == [256, 256]
    assert raw["source"]["dataset"] == "cracktile_real" and "licence" in raw["source"]
    t = load_truth(path)
    assert t.blocks, "a photo with no whole tile is skipped, not annotated empty"
    for k, (block, braw) in enumerate(zip(t.blocks, raw["blocks"])):
        cells = {(c.row, c.col): c for c in block.cells(k)}
        listed = [tuple(rc) for name in CELL_LISTS for rc in braw.get(name, [])]
        # Every listed cell is a real whole cell of its block, and in one list only.
        assert set(listed) <= set(cells), f"block {k} lists cells outside the block"
        assert len(listed) == len(set(listed)), f"block {k} lists a cell twice"
        for c in cells.values():
            # Whole cells lie inside the photo (pixel centres 0..255, half a pixel of slack to the edge).
            assert np.all(c.corners >= -0.5) and np.all(c.corners <= 255.5), (k, c.row, c.col)
            assert c.side_px >= 8.0  # no tile under 8 px was annotated (the mosaic 035 has 11-15 px)


def test_the_bench_has_cracked_and_sound_cells():
    labels = [c.label for p in PATHS for c in load_truth(p).cells()]
    assert labels.count("cracked") >= 20 and labels.count("sound") >= 20

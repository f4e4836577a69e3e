"""The committed real-photo fixtures: each annotation reads, names its image and fits inside it."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyehand.datasets.lattice_truth import load_truth

DATA = Path(__file__).resolve().parents[1] / "data" / "real_walls"
STEMS = sorted(p.stem for p in (DATA / "truth").glob("*.json"))


def test_fixtures_present():
    assert len(STEMS) >= 3


@pytest.mark.parametrize("stem", STEMS)
def test_fixture_annotation_matches_its_image(stem):
    truth = load_truth(DATA / "truth" / f"{stem}.json")
    image = cv2.imread(str(DATA / "images" / truth.image))
    assert image is not None, truth.image
    h, w = image.shape[:2]
    assert truth.image_size == (w, h)
    assert max(w, h) <= 800  # fixtures are resized copies
    for cell in truth.cells():
        # Every truth cell lies within the photo (0.5 px: pixel-centre convention at the border).
        assert np.all(cell.corners >= -0.5) and np.all(cell.corners[:, 0] <= w - 0.5) and np.all(cell.corners[:, 1] <= h - 0.5)
    if "no_tiles" in truth.tags:
        assert truth.blocks == ()


def test_fixture_sources_are_listed():
    text = (DATA / "SOURCES.md").read_text()
    for stem in STEMS:
        image = json.loads((DATA / "truth" / f"{stem}.json").read_text())["image"]
        assert image in text

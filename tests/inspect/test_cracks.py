"""The classical detector keeps cracks and ignores speckle, veins and plain glaze."""

import numpy as np
import pytest

from eyehand.datasets.synthetic import draw_polyline_coverage
from eyehand.inspect.cracks import CrackDetectorParams, crack_mask, crack_score_map


def _tile(rng, size=240, level=170.0):
    return np.full((size, size), level, np.float32) + rng.normal(0, 2.0, (size, size)).astype(np.float32)


def _with_crack(img, width=2.0, depth=70.0):
    pts = np.array([[30, 40], [110, 120], [200, 150]], float)
    cov = draw_polyline_coverage(img.shape, pts, np.full(3, width))
    return img - depth * cov, cov > 0.5


def test_score_is_a_probability_map():
    rng = np.random.default_rng(0)
    img, _ = _with_crack(_tile(rng))
    s = crack_score_map(np.clip(img, 0, 255).astype(np.uint8))
    assert s.dtype == np.float32 and s.shape == img.shape
    assert 0.0 <= s.min() and s.max() <= 1.0


@pytest.mark.parametrize("width", [1.0, 3.0, 6.0])
def test_crack_found(width):
    rng = np.random.default_rng(1)
    img, truth = _with_crack(_tile(rng), width=width)
    u8 = np.clip(img, 0, 255).astype(np.uint8)
    m = crack_mask(crack_score_map(u8), u8)
    recall = (m & truth).sum() / truth.sum()
    precision = (m & truth).sum() / max(1, m.sum())
    assert recall > 0.8 and precision > 0.7


def test_speckle_is_ignored():
    rng = np.random.default_rng(2)
    img = _tile(rng)
    yy, xx = np.mgrid[0:240, 0:240]
    for _ in range(150):  # round glaze speckles, 1-3 px radius, high contrast
        x, y, r = rng.uniform(5, 235), rng.uniform(5, 235), rng.uniform(1, 3)
        img[(xx - x) ** 2 + (yy - y) ** 2 <= r * r] -= 60
    u8 = np.clip(img, 0, 255).astype(np.uint8)
    assert not crack_mask(crack_score_map(u8), u8).any()


def test_low_contrast_veins_are_ignored():
    rng = np.random.default_rng(3)
    img = _tile(rng)
    yy, xx = np.mgrid[0:240, 0:240].astype(np.float32)
    veins = np.abs(np.sin((xx * 0.8 + yy * 0.6) / 25 + 2 * np.sin(yy / 40))) ** 0.4
    img -= 14 * (1 - veins)  # marble veins: 14 gray levels deep, below the 22-level contrast
    u8 = np.clip(img, 0, 255).astype(np.uint8)
    assert not crack_mask(crack_score_map(u8), u8).any()


def test_unknown_detector_named():
    with pytest.raises(ValueError, match="detector"):
        crack_score_map(np.zeros((20, 20), np.uint8), detector="magic")


def test_short_pieces_dropped():
    rng = np.random.default_rng(4)
    img = _tile(rng)
    cov = draw_polyline_coverage(img.shape, np.array([[100, 100], [108, 104]], float), np.full(2, 2.0))
    u8 = np.clip(img - 70 * cov, 0, 255).astype(np.uint8)
    p = CrackDetectorParams()
    assert not crack_mask(crack_score_map(u8), u8, p).any()

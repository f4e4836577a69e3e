"""Tests for the learned crack detector (ONNX weights run through cv2.dnn)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyehand.inspect.learned import WEIGHTS, learned_score_map, preprocess

SHARED = Path(__file__).resolve().parents[3] / "shared" / "datasets"


def _surface(shape=(45, 70), seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    image = rng.integers(120, 170, shape, dtype=np.uint8)
    cv2.line(image, (3, 5), (shape[1] - 4, shape[0] - 6), 30, 2)
    return image


def test_weights_ship_in_package_under_5_mb():
    path = resources.files("eyehand.inspect") / "data" / WEIGHTS
    assert path.is_file() and len(path.read_bytes()) <= 5 * 1024 * 1024


@pytest.mark.parametrize("shape", [(45, 70), (16, 16), (1, 1), (5, 200)])
def test_shape_dtype_range_for_any_size(shape):
    score = learned_score_map(np.full(shape, 128, np.uint8) if min(shape) < 10
                              else _surface(shape))
    assert score.shape == shape and score.dtype == np.float32
    assert np.all((score >= 0) & (score <= 1))


def test_gray_and_equal_channel_bgr_agree():
    gray = _surface()
    bgr = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    # cvtColor of equal channels returns the same gray, so the maps match exactly.
    np.testing.assert_array_equal(learned_score_map(gray), learned_score_map(bgr))


def test_invariant_to_exposure_and_contrast():
    image = _surface()                           # gray levels in [30, 170)
    brighter = image + np.uint8(40)              # max 169 + 40 < 255: no clipping
    stretched = (image.astype(np.int32) * 3 // 2).astype(np.uint8)   # exact x1.5, max 253
    # Per-image standardisation removes any a*x + b with a > 0 (up to float rounding and
    # the floor division's 0.5 gray level on odd pixels, ~0.5/std after normalising).
    np.testing.assert_allclose(preprocess(brighter), preprocess(image), atol=1e-5)
    np.testing.assert_allclose(learned_score_map(brighter), learned_score_map(image),
                               atol=1e-4)
    assert np.abs(preprocess(stretched) - preprocess(image)).max() < 0.05


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.float32), np.zeros((4, 4, 2), np.uint8),
                                 np.zeros(4, np.uint8)])
def test_bad_input_raises(bad):
    with pytest.raises(ValueError, match="uint8"):
        learned_score_map(bad)


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/datasets is absent")
def test_scores_cracks_above_background_on_held_out_images():
    from eyehand.datasets.folder import load_folder_dataset, read_sample

    for name in ("crackforest", "masonry_dais"):
        ds = load_folder_dataset(SHARED / name, split="test")
        for sample in ds.samples[:3]:
            image, mask = read_sample(sample)
            score = learned_score_map(image)
            assert score[mask].mean() > score[~mask].mean() + 0.2, sample.stem

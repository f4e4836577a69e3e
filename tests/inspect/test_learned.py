"""Tests for the learned crack detector (ONNX weights run through cv2.dnn)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyehand.inspect.learned import (
    BORDER,
    CELL,
    FEATURES,
    WEIGHTS,
    head_probability,
    image_features,
    learned_detect,
    learned_score_map,
    load_head,
    preprocess,
    run_net,
)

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


@pytest.mark.parametrize("shape", [(45, 70), (16, 16), (1, 1), (33, 200)])
def test_cell_map_covers_the_image_in_16_px_cells(shape):
    image = np.full(shape, 128, np.uint8) if min(shape) < 10 else _surface(shape)
    out = learned_detect(image)
    # ceil(side / 16) cells: the image is padded up to a multiple of 16 first.
    assert out.cells.shape == (-(-shape[0] // CELL), -(-shape[1] // CELL))
    assert out.cells.dtype == np.float32 and np.all((out.cells >= 0) & (out.cells <= 1))
    assert 0.0 <= out.image_score <= 1.0
    np.testing.assert_array_equal(out.score, learned_score_map(image))
    assert out.to_dict()["cells_shape"] == list(out.cells.shape)


def test_head_probability_is_a_logistic_regression():
    head = {"mean": [1.0, 2.0], "scale": [2.0, 4.0], "coef": [0.5, -1.0], "intercept": 0.25}
    # Standardised features (3-1)/2 = 1 and (6-2)/4 = 1; logit 0.5 - 1 + 0.25 = -0.25.
    assert head_probability(np.array([3.0, 6.0]), head) == pytest.approx(
        1 / (1 + np.exp(0.25)), rel=1e-12)


def test_image_features_pool_only_the_unpadded_image():
    h, w = 40, 24                                    # padded to 48 x 32 by the net
    rng = np.random.default_rng(1)
    outputs, clean = {}, {}
    for name, stride in FEATURES:
        f = rng.random((1, 3, 48 // stride, 32 // stride)).astype(np.float32)
        clean[name] = f.copy()
        f[..., -(-h // stride):, :] = 99.0           # padding rows and columns: ignored
        f[..., -(-w // stride):] = 99.0
        outputs[name] = f
    score = np.zeros((1, 1, 48, 32), np.float32)
    score[0, 0, 5, 5] = 0.9                          # within BORDER of the edge: not "inner"
    score[0, 0, 20, 12] = 0.6
    score[0, 0, 45, 3] = 1.0                         # padding
    # Padding is < 16 px, so every one of the ceil(H/16) x ceil(W/16) cells is kept.
    cells = np.full((1, 1, 3, 2), 0.2, np.float32)
    cells[0, 0, 2, 1] = 0.8
    outputs.update(logits=score, cells=cells)
    feats = image_features(outputs, (h, w))
    assert BORDER > 5
    # 2 poolings x 3 channels per layer, then the four map statistics.
    assert feats.shape == (2 * 3 * len(FEATURES) + 4,)
    stride = FEATURES[0][1]
    first = clean[FEATURES[0][0]][0][:, :-(-h // stride), :-(-w // stride)]
    np.testing.assert_allclose(feats[:3], first.mean(axis=(1, 2)), rtol=1e-6)
    np.testing.assert_allclose(feats[3:6], first.max(axis=(1, 2)), rtol=1e-6)
    inner_max, cell_max, score_mean, cell_mean = feats[-4:]
    assert inner_max == pytest.approx(0.6) and cell_max == pytest.approx(0.8)
    assert score_mean == pytest.approx((0.9 + 0.6) / (h * w))
    assert cell_mean == pytest.approx((5 * 0.2 + 0.8) / 6)


def test_shipped_head_takes_the_nets_features():
    outputs, shape = run_net(_surface())
    head = load_head()
    n = len(image_features(outputs, shape))
    assert len(head["coef"]) == len(head["mean"]) == len(head["scale"]) == n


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

"""mse / psnr against scikit-image and cv2.PSNR, plus hand-computed values."""

import math

import cv2
import numpy as np
import pytest
from skimage.metrics import mean_squared_error, peak_signal_noise_ratio

from eyehand.vision.metrics import mse, psnr


def _pair(dtype=np.uint8, shape=(40, 50, 3), seed=0):
    rng = np.random.default_rng(seed)
    hi = np.iinfo(dtype).max
    a = rng.integers(0, hi, shape, dtype=dtype, endpoint=True)
    noise = rng.integers(-(hi // 20), hi // 20, shape, endpoint=True)
    b = np.clip(a.astype(np.int64) + noise, 0, hi).astype(dtype)
    return a, b


def test_hand_computed_values():
    a = np.zeros((2, 2), np.uint8)
    b = np.array([[0, 10], [0, 0]], np.uint8)
    assert mse(a, b) == 25.0  # 10^2 / 4
    assert mse(b, a) == 25.0  # no uint8 wrap-around when b > a or a > b
    assert psnr(a, b) == pytest.approx(10 * math.log10(255**2 / 25))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_match_skimage_for_integer_images(dtype):
    a, b = _pair(dtype)
    assert mse(a, b) == pytest.approx(mean_squared_error(a, b), rel=1e-12)
    assert psnr(a, b) == pytest.approx(peak_signal_noise_ratio(a, b), rel=1e-12)


def test_match_cv2_psnr():
    a, b = _pair(np.uint8)
    assert psnr(a, b) == pytest.approx(cv2.PSNR(a, b), rel=1e-9)
    assert psnr(a, b, data_range=100) == pytest.approx(cv2.PSNR(a, b, 100.0), rel=1e-9)


def test_float_default_range_is_reference_span():
    rng = np.random.default_rng(3)
    a = rng.uniform(-2.0, 3.0, (30, 30))
    b = a + rng.normal(0, 0.1, a.shape)
    span = a.max() - a.min()
    assert psnr(a, b) == pytest.approx(peak_signal_noise_ratio(a, b, data_range=span), rel=1e-12)
    assert psnr(a, b, data_range=5.0) == pytest.approx(peak_signal_noise_ratio(a, b, data_range=5.0), rel=1e-12)


def test_identical_images_give_infinite_psnr():
    a, _ = _pair()
    assert mse(a, a.copy()) == 0.0
    assert psnr(a, a.copy()) == math.inf


def test_shape_mismatch_names_both_shapes():
    with pytest.raises(ValueError, match=r"\(4, 5\) and \(5, 4\)"):
        mse(np.zeros((4, 5)), np.zeros((5, 4)))
    with pytest.raises(ValueError, match=r"\(4, 5\) and \(4, 5, 3\)"):
        psnr(np.zeros((4, 5), np.uint8), np.zeros((4, 5, 3), np.uint8))


def test_constant_float_reference_needs_explicit_range():
    a = np.ones((4, 4))
    with pytest.raises(ValueError, match="data_range"):
        psnr(a, a * 0.5)
    assert psnr(a, a * 0.5, data_range=1.0) == pytest.approx(10 * math.log10(1 / 0.25))


def test_psnr_decreases_with_more_noise():
    rng = np.random.default_rng(5)
    a = rng.integers(0, 256, (64, 64), dtype=np.uint8)
    values = [psnr(a, np.clip(a + rng.normal(0, s, a.shape), 0, 255).astype(np.uint8)) for s in (1, 4, 16)]
    assert values[0] > values[1] > values[2]

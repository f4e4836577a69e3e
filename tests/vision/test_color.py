"""to_gray / to_bgr / check_image: known answers from the BT.601 formula, shapes, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from eyehand.vision.color import check_image, to_bgr, to_gray


def _bgr(seed=0, shape=(17, 23, 3)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def test_to_gray_matches_bt601_formula():
    img = _bgr()
    b, g, r = (img[:, :, i].astype(float) for i in range(3))
    expected = 0.299 * r + 0.587 * g + 0.114 * b
    out = to_gray(img)
    assert out.shape == img.shape[:2] and out.dtype == np.uint8
    # OpenCV works in fixed point (14-bit weights): within one grey level of the exact value.
    assert np.abs(out - expected).max() <= 1.0


def test_to_gray_ignores_alpha_and_passes_gray_through():
    img = _bgr()
    alpha = np.full(img.shape[:2] + (1,), 7, np.uint8)
    np.testing.assert_array_equal(to_gray(np.concatenate([img, alpha], axis=2)), to_gray(img))
    gray = img[:, :, 0]
    assert to_gray(gray) is gray
    np.testing.assert_array_equal(to_gray(gray[:, :, None]), gray)


@settings(max_examples=30, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_gray_replicated_to_bgr_round_trips(gray):
    # The weights sum to 1, so a neutral colour keeps its level exactly.
    bgr = to_bgr(gray)
    assert bgr.shape == gray.shape + (3,)
    np.testing.assert_array_equal(to_gray(bgr), gray)


def test_to_bgr_drops_alpha_and_copies():
    img = _bgr()
    out = to_bgr(np.dstack([img, img[:, :, 0]]))
    np.testing.assert_array_equal(out, img)
    copy = to_bgr(img)
    assert copy is not img and np.array_equal(copy, img)


@pytest.mark.parametrize(
    "bad, exc, words",
    [
        (None, TypeError, "frame must be a numpy array"),
        ("img.png", TypeError, "numpy array"),
        (np.zeros((4, 4), object), TypeError, "real numbers"),
        (np.zeros(5, np.uint8), ValueError, "(H, W) or (H, W, C)"),
        (np.zeros((2, 2, 2, 2), np.uint8), ValueError, "shape (2, 2, 2, 2)"),
        (np.zeros((4, 4, 2), np.uint8), ValueError, "1 or 3 or 4 channels"),
        (np.zeros((0, 4), np.uint8), ValueError, "empty"),
    ],
)
def test_check_image_rejects_with_named_argument(bad, exc, words):
    with pytest.raises(exc) as info:
        check_image(bad, "frame")
    assert "frame" in str(info.value) and words in str(info.value)


def test_check_image_dtype_and_passthrough():
    img = _bgr()
    assert check_image(img) is img
    with pytest.raises(TypeError, match="gray must have dtype uint8, got float64"):
        check_image(img.astype(float), "gray", dtype=np.uint8)
    with pytest.raises(TypeError, match="image must have dtype uint8"):
        to_gray(img.astype(np.float32))
    np.testing.assert_array_equal(check_image([[1, 2], [3, 4]]), [[1, 2], [3, 4]])

"""Edge detectors: known answers on ramps and drawn shapes, peers (OpenCV, scikit-image,
SciPy), shapes/dtypes, bad input and a symmetry property."""

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi
import skimage.filters
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from eyehand.vision.edges import (
    EDGE_METHODS,
    canny,
    canny_thresholds,
    detect_edges,
    laplacian_of_gaussian,
    prewitt,
    sobel,
)


def _smooth_noise(shape=(60, 70), seed=0):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, shape), (0, 0), 2)


def _rectangle(noise=3.0, seed=1):
    """Gray 100 background, gray 200 rectangle x 30..89, y 20..79, Gaussian noise."""
    img = np.full((100, 120), 100.0)
    img[20:80, 30:90] = 200.0
    img += np.random.default_rng(seed).normal(0, noise, img.shape)
    boundary = np.zeros(img.shape, bool)
    boundary[20:80, 30:90] = True
    boundary &= ~ndi.binary_erosion(boundary)
    return np.clip(img, 0, 255).round().astype(np.uint8), boundary


def test_gradients_of_a_ramp_are_its_slope():
    x = np.arange(40, dtype=np.float64)
    ramp = np.tile(3.0 * x, (30, 1))  # 3 gray levels per pixel along x
    diagonal = 3.0 * x[None, :] + 4.0 * np.arange(30.0)[:, None]
    for op in (sobel, prewitt):
        mag = op(ramp)
        assert mag.dtype == np.float32 and mag.shape == ramp.shape
        np.testing.assert_allclose(mag[1:-1, 1:-1], 3.0, rtol=1e-5)
        np.testing.assert_allclose(op(diagonal)[1:-1, 1:-1], 5.0, rtol=1e-5)  # |(3, 4)| = 5


@pytest.mark.parametrize("ours, theirs", [(sobel, skimage.filters.sobel), (prewitt, skimage.filters.prewitt)])
def test_gradients_match_skimage_up_to_sqrt2(ours, theirs):
    # scikit-image's kernels have gain 2 and it returns sqrt((gx^2 + gy^2) / 2):
    # 2 / sqrt(2) = sqrt(2) times our per-pixel magnitude. Borders differ (reflect modes).
    img = _smooth_noise()
    np.testing.assert_allclose(theirs(img)[1:-1, 1:-1], np.sqrt(2) * ours(img)[1:-1, 1:-1], rtol=1e-4, atol=1e-6)


def test_log_matches_scipy_gaussian_laplace():
    img = _smooth_noise((80, 80))
    ours = laplacian_of_gaussian(img, sigma=2.0)
    ref = ndi.gaussian_laplace(img, 2.0)
    # A 3x3 discrete Laplacian of the sampled Gaussian vs SciPy's sampled second derivative
    # of the Gaussian: they differ at O(h^2 / sigma^2) ~ a few per cent of the peak.
    inner = (slice(10, -10), slice(10, -10))
    assert np.abs(ours[inner] - ref[inner]).max() <= 0.05 * np.abs(ref[inner]).max()


def test_log_sign_convention():
    img = np.zeros((41, 41), np.float32)
    img[20, 20] = 255.0  # a bright point: the LoG is negative at its centre
    response = laplacian_of_gaussian(img, sigma=2.0)
    assert response[20, 20] < 0 and response[20, 20] == response.min()


def test_canny_auto_thresholds_from_median_and_match_cv2():
    img, _ = _rectangle()
    m = float(np.median(img))
    low, high = canny_thresholds(img, 0.33)
    assert (low, high) == pytest.approx((0.67 * m, min(255.0, 1.33 * m)))
    np.testing.assert_array_equal(canny(img), cv2.Canny(img, low, high, apertureSize=3, L2gradient=True))
    np.testing.assert_array_equal(canny(img, 10, 50), cv2.Canny(img, 10, 50, apertureSize=3, L2gradient=True))


@pytest.mark.parametrize("method", EDGE_METHODS)
def test_every_method_finds_the_rectangle_outline(method):
    img, boundary = _rectangle()
    edges = detect_edges(img, method)
    assert edges.shape == img.shape and edges.dtype == np.uint8
    assert set(np.unique(edges)) <= {0, 255}
    on = edges > 0
    # Distance of every edge pixel to the true outline: edges sit on the step (which lies
    # between two pixel rows), so within 2 px for the thin detectors and the thick gradients.
    dist_to_outline = ndi.distance_transform_edt(~boundary)
    assert np.mean(dist_to_outline[on] <= 2) >= 0.97
    dist_to_edges = ndi.distance_transform_edt(~on)
    assert np.mean(dist_to_edges[boundary] <= 2) >= 0.95  # the outline is covered


def test_flat_image_has_no_edges():
    flat = np.full((32, 32), 128, np.uint8)
    for method in EDGE_METHODS:
        assert not detect_edges(flat, method).any()


def test_explicit_thresholds_are_used():
    img, _ = _rectangle()
    # The step is 100 levels across 1 pixel: per-pixel magnitude ~ 100 / 2 at the edge.
    assert not detect_edges(img, "sobel", threshold=60).any()
    assert detect_edges(img, "sobel", threshold=30).any()
    assert detect_edges(img, "log", strength=1e9).sum() == 0


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda: detect_edges(np.zeros((8, 8), np.uint8), "roberts"), ValueError, "method must be one of"),
        (lambda: sobel(np.zeros((8, 8, 3), np.uint8)), ValueError, "to_gray"),
        (lambda: canny(np.zeros((8, 8), np.float32)), TypeError, "dtype uint8"),
        (lambda: canny(np.zeros((8, 8), np.uint8), 50, 10), ValueError, "above high"),
        (lambda: laplacian_of_gaussian(np.zeros((8, 8)), sigma=0), ValueError, "sigma"),
        (lambda: detect_edges(np.zeros((8, 8), np.uint8), "sobel", sigma=2), TypeError, "sigma"),
    ],
)
def test_bad_input(call, exc, words):
    with pytest.raises(exc, match=words):
        call()


@settings(max_examples=25, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(3, 20), st.integers(3, 20))))
def test_gradient_magnitude_commutes_with_transpose(img):
    # The x and y kernels are transposes of each other, and the border rule is symmetric.
    for op in (sobel, prewitt):
        np.testing.assert_allclose(op(img.T), op(img).T, rtol=1e-5, atol=1e-4)

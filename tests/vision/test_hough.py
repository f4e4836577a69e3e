"""Hough lines and circles on drawn shapes with known parameters."""

import cv2
import numpy as np
import pytest

from eyehand.vision.hough import hough_circles, hough_lines, hough_lines_p


def _draw_line(img, rho, theta):
    """Draw x cos(theta) + y sin(theta) = rho across the whole image."""
    n = np.array([np.cos(theta), np.sin(theta)])
    p0 = rho * n
    d = np.array([-n[1], n[0]]) * 2000
    a, b = np.round(p0 + d).astype(int), np.round(p0 - d).astype(int)
    cv2.line(img, tuple(map(int, a)), tuple(map(int, b)), 255, 1)


TRUE_LINES = [(60.0, np.radians(20)), (150.0, np.radians(95)), (-30.0, np.radians(150))]


def test_standard_hough_recovers_drawn_lines():
    edges = np.zeros((240, 320), np.uint8)
    for rho, theta in TRUE_LINES:
        _draw_line(edges, rho, theta)
    lines = hough_lines(edges, threshold=100)
    assert lines.ndim == 2 and lines.shape[1] == 2 and lines.dtype == np.float64
    for rho, theta in TRUE_LINES:
        # OpenCV reports theta in [0, pi); the true angles are far from the wrap at 0/pi, so
        # each line has exactly one (rho, theta) form to compare with.
        best = min(((abs(r - rho), abs(t - theta)) for r, t in lines), key=lambda e: e[0] + 100 * e[1])
        assert best[0] <= 1.5 and best[1] <= np.radians(1.01)


def test_votes_column_counts_pixels():
    edges = np.zeros((100, 200), np.uint8)
    edges[40, 10:190] = 255  # 180 pixels on y = 40: theta = pi/2, rho = 40
    lines = hough_lines(edges, threshold=100, votes=True)
    assert lines.shape[1] == 3
    rho, theta, votes = lines[0]
    assert (rho, theta) == pytest.approx((40.0, np.pi / 2), abs=1e-6)
    assert votes == 180


def test_theta_range_restricts_the_search():
    edges = np.zeros((100, 100), np.uint8)
    edges[50, :] = 255
    edges[:, 20] = 255
    near_vertical = hough_lines(edges, threshold=80, min_theta=0.0, max_theta=np.radians(10))
    assert len(near_vertical) >= 1 and np.all(near_vertical[:, 1] <= np.radians(10))
    assert near_vertical[0] == pytest.approx([20.0, 0.0], abs=1e-6)


def test_probabilistic_hough_recovers_segment_end_points():
    edges = np.zeros((200, 300), np.uint8)
    cv2.line(edges, (20, 30), (250, 30), 255, 1)
    cv2.line(edges, (100, 50), (100, 180), 255, 1)
    segs = hough_lines_p(edges, threshold=50, min_line_length=50, max_line_gap=3)
    assert segs.shape[1] == 4 and segs.dtype == np.float64
    want = [np.array([20, 30, 250, 30]), np.array([100, 50, 100, 180])]
    for w in want:
        dists = [min(np.abs(s - w).max(), np.abs(s[[2, 3, 0, 1]] - w).max()) for s in segs]
        assert min(dists) <= 1.0  # end points are edge pixels themselves


def test_gaps_split_or_join_segments():
    edges = np.zeros((50, 200), np.uint8)
    edges[25, 10:90] = 255
    edges[25, 96:190] = 255  # a 6-pixel gap
    joined = hough_lines_p(edges, threshold=30, min_line_length=150, max_line_gap=10)
    split = hough_lines_p(edges, threshold=30, min_line_length=150, max_line_gap=2)
    assert len(joined) == 1 and len(split) == 0


@pytest.mark.parametrize("method, kw", [("gradient", dict(param2=20)), ("gradient_alt", dict(dp=1.5, param1=300, param2=0.9))])
def test_circles_recovered(method, kw):
    truth = np.array([[80, 90, 30], [220, 140, 45], [300, 60, 20]], float)
    img = np.full((240, 360), 40, np.uint8)
    for x, y, r in truth:
        cv2.circle(img, (int(x), int(y)), int(r), 220, -1, lineType=cv2.LINE_AA)
    img = cv2.GaussianBlur(img, (5, 5), 1.0)
    found = hough_circles(img, min_dist=30, min_radius=10, max_radius=60, method=method, **kw)
    assert found.shape[1] == 3 and found.dtype == np.float64
    assert len(found) == len(truth)
    for x, y, r in truth:
        d = np.hypot(found[:, 0] - x, found[:, 1] - y)
        i = np.argmin(d)
        # The accumulator cell is dp pixels and gradients are quantised: ~1-2 px.
        assert d[i] <= 2.0 and abs(found[i, 2] - r) <= 2.0


def test_nothing_found_gives_empty_arrays():
    blank = np.zeros((64, 64), np.uint8)
    assert hough_lines(blank).shape == (0, 2)
    assert hough_lines(blank, votes=True).shape == (0, 3)
    assert hough_lines_p(blank).shape == (0, 4)
    assert hough_circles(blank).shape == (0, 3)


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda: hough_lines(np.zeros((8, 8), np.float32)), TypeError, "edges must have dtype"),
        (lambda: hough_lines(np.zeros((8, 8, 3), np.uint8)), ValueError, "edges must be a"),
        (lambda: hough_lines(np.zeros((8, 8), np.uint8), rho=0), ValueError, "rho"),
        (lambda: hough_lines(np.zeros((8, 8), np.uint8), min_theta=2, max_theta=1), ValueError, "min_theta"),
        (lambda: hough_circles(np.zeros((8, 8), np.uint8), method="ransac"), ValueError, "method"),
        (lambda: hough_circles(np.zeros((8, 8, 3), np.uint8)), ValueError, "gray"),
    ],
)
def test_bad_input(call, exc, words):
    with pytest.raises(exc, match=words):
        call()

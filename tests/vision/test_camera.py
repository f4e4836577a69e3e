"""PinholeCamera against OpenCV's projectPoints / undistortPoints and closed forms."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eyehand.vision.camera import PinholeCamera

DIST = (-0.28, 0.09, 0.001, -0.0005, 0.01)  # a typical wide-angle webcam lens


def _camera(dist=(0.0,) * 5):
    return PinholeCamera(800.0, 790.0, 319.5, 241.0, 640, 480, dist=dist)


def _points(n=200, seed=0):
    """Points in the camera frame whose images fall inside a 640 x 480 frame."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.5, 3.0, n)
    return np.column_stack([rng.uniform(-0.38, 0.38, n) * z, rng.uniform(-0.29, 0.29, n) * z, z])


@pytest.mark.parametrize("dist", [(0.0,) * 5, DIST])
def test_project_matches_cv2_project_points(dist):
    cam = _camera(dist)
    P = _points()
    expected, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), cam.K, np.asarray(dist))
    np.testing.assert_allclose(cam.project(P), expected.reshape(-1, 2), atol=1e-9)


def test_ideal_projection_closed_form():
    cam = _camera()
    # u = fx X / Z + cx, v = fy Y / Z + cy
    assert cam.project([0.2, -0.1, 2.0])[0] == pytest.approx([800 * 0.1 + 319.5, 790 * -0.05 + 241.0])
    np.testing.assert_array_equal(cam.K, [[800, 0, 319.5], [0, 790, 241.0], [0, 0, 1]])


def test_points_behind_the_camera_are_nan():
    uv = _camera(DIST).project([[0.1, 0.1, -1.0], [0.0, 0.0, 0.0], [0.1, 0.1, 1.0]])
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()


@pytest.mark.parametrize("dist", [(0.0,) * 5, DIST])
def test_unproject_inverts_project(dist):
    cam = _camera(dist)
    P = _points()
    back = cam.unproject(cam.project(P), P[:, 2])
    # undistortPoints iterates a fixed number of times: sub-micrometre at these distances.
    np.testing.assert_allclose(back, P, atol=1e-5)
    np.testing.assert_allclose(cam.project(back), cam.project(P), atol=1e-3)


def test_normalized_from_pixels_matches_cv2_undistort_points():
    cam = _camera(DIST)
    uv = cam.project(_points())
    expected = cv2.undistortPoints(uv.reshape(-1, 1, 2), cam.K, np.asarray(DIST)).reshape(-1, 2)
    np.testing.assert_allclose(cam.normalized_from_pixels(uv), expected, atol=1e-12)


def test_from_fov_puts_the_fov_edge_on_the_image_edge():
    cam = PinholeCamera.from_fov(640, 480, 60.0)
    # A ray at half the horizontal FOV lands on the outer edge of the last pixel column,
    # u = W - 0.5, with pixel centres at integers.
    half = np.radians(30.0)
    assert cam.project([np.tan(half), 0.0, 1.0])[0, 0] == pytest.approx(639.5)
    assert cam.project([-np.tan(half), 0.0, 1.0])[0, 0] == pytest.approx(-0.5)
    assert (cam.cx, cam.cy) == (319.5, 239.5)


@settings(max_examples=25, deadline=None)
@given(st.sampled_from([0.25, 0.5, 2.0, 3.0]), st.floats(-0.3, 0.3), st.floats(-0.2, 0.2))
def test_scaled_keeps_the_pixel_centre_convention(s, x, y):
    # A pixel's edges (u - 0.5, u + 0.5) scale by s: u' = (u + 0.5) s - 0.5.
    cam = _camera()
    big = cam.scaled(s)
    uv = cam.project([x, y, 1.0])[0]
    np.testing.assert_allclose(big.project([x, y, 1.0])[0], (uv + 0.5) * s - 0.5, atol=1e-9)
    assert (big.width, big.height) == (round(640 * s), round(480 * s))


def test_undistort_image_straightens_a_distorted_grid():
    cam = _camera(DIST)
    ideal = _camera()
    # Draw dots where the lens puts them, undistort, and find them at the ideal positions.
    P = np.array([[x, y, 1.0] for x in np.linspace(-0.3, 0.3, 5) for y in np.linspace(-0.2, 0.2, 4)])
    img = np.zeros((480, 640), np.uint8)
    for u, v in cam.project(P):
        cv2.circle(img, (int(round(u * 16)), int(round(v * 16))), 3 * 16, 255, -1, cv2.LINE_AA, shift=4)
    out = cam.undistort_image(img)
    n, _, _, centroids = cv2.connectedComponentsWithStats((out > 60).astype(np.uint8))
    assert n - 1 == len(P)
    expected = ideal.project(P)
    d = np.linalg.norm(centroids[1:, None, :] - expected[None], axis=2).min(axis=1)
    # Dots are stretched by the local magnification; their centroids stay within ~0.5 px.
    assert d.max() < 0.6
    assert _camera().undistort_image(img) is not img


@pytest.mark.parametrize(
    "kw, words",
    [
        (dict(fx=0.0), "focal lengths"),
        (dict(width=0), "image size"),
        (dict(dist=(0.1, 0.0)), "5 coefficients"),
    ],
)
def test_bad_parameters(kw, words):
    args = dict(fx=500.0, fy=500.0, cx=10.0, cy=10.0, width=20, height=20)
    args.update(kw)
    with pytest.raises(ValueError, match=words):
        PinholeCamera(**args)


def test_project_rejects_bad_shape():
    with pytest.raises(ValueError, match="c_P"):
        _camera().project(np.zeros((3, 2)))

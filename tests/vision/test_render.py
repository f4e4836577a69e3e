"""render_plane / wall_to_image_homography against projecting wall points with the camera."""

import cv2
import numpy as np
import pytest

from eyehand.vision.camera import PinholeCamera
from eyehand.vision.render import render_plane, wall_to_image_homography

S = 0.001  # metres per texture pixel
DIST = (-0.25, 0.07, 0.0005, -0.0005, 0.0)


def _rot(rx_deg, ry_deg):
    rx, ry = np.radians([rx_deg, ry_deg])
    Rx = np.array([[1, 0, 0], [0, np.cos(rx), -np.sin(rx)], [0, np.sin(rx), np.cos(rx)]])
    Ry = np.array([[np.cos(ry), 0, np.sin(ry)], [0, 1, 0], [-np.sin(ry), 0, np.cos(ry)]])
    return Rx @ Ry


def _c_T_w(texture_shape, tilt=(20.0, -15.0), distance=0.5):
    """Wall pose with the texture centre on the optical axis at `distance`, tilted."""
    h, w = texture_shape[:2]
    centre_w = np.array([(w - 1) / 2 * S, (h - 1) / 2 * S, 0.0])
    R = _rot(*tilt)
    c_T_w = np.eye(4)
    c_T_w[:3, :3] = R
    c_T_w[:3, 3] = np.array([0.0, 0.0, distance]) - R @ centre_w
    return c_T_w


def _project_texture_points(cam, c_T_w, uv_tex):
    """Texture pixel (u, v) -> wall point (u s, v s, 0) -> camera frame -> pixels."""
    uv_tex = np.asarray(uv_tex, float)
    w_P = np.column_stack([uv_tex * S, np.zeros(len(uv_tex)), np.ones(len(uv_tex))])
    return cam.project((w_P @ c_T_w.T)[:, :3])


def _dot_texture():
    """Black texture with 5 x 5 white squares centred at known texture pixels."""
    tex = np.zeros((300, 400), np.uint8)
    centres = [(u, v) for u in (40, 140, 200, 260, 360) for v in (40, 150, 260)]
    for u, v in centres:
        tex[v - 2 : v + 3, u - 2 : u + 3] = 255
    return tex, np.array(centres, float)


def _weighted_centroids(img, n):
    count, labels, _, _ = cv2.connectedComponentsWithStats((img > 0).astype(np.uint8))
    assert count - 1 == n
    w = img.astype(float)
    ys, xs = np.indices(img.shape)
    idx = labels.ravel()
    mass = np.bincount(idx, w.ravel())[1:]
    return np.column_stack([np.bincount(idx, (w * xs).ravel())[1:] / mass, np.bincount(idx, (w * ys).ravel())[1:] / mass])


def _match(found, expected):
    d = np.linalg.norm(found[:, None, :] - expected[None], axis=2)
    return d.min(axis=1)


def test_homography_matches_camera_projection():
    cam = PinholeCamera(900.0, 880.0, 330.0, 250.0, 640, 480)
    c_T_w = _c_T_w((300, 400))
    H = wall_to_image_homography(cam, c_T_w, S)
    uv_tex = np.random.default_rng(0).uniform(0, 400, (50, 2))
    mapped = cv2.perspectiveTransform(uv_tex.reshape(-1, 1, 2), H).reshape(-1, 2)
    np.testing.assert_allclose(mapped, _project_texture_points(cam, c_T_w, uv_tex), atol=1e-9)
    assert H[2, 2] == pytest.approx(1.0)


@pytest.mark.parametrize("dist", [(0.0,) * 5, DIST])
@pytest.mark.parametrize("tilt", [(0.0, 0.0), (25.0, -20.0)])
def test_rendered_dots_land_where_the_camera_projects_them(dist, tilt):
    cam = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480, dist=dist)
    tex, centres = _dot_texture()
    c_T_w = _c_T_w(tex.shape, tilt=tilt)
    img = render_plane(tex, cam, c_T_w, S)
    assert img.shape == (480, 640) and img.dtype == np.uint8
    found = _weighted_centroids(img, len(centres))
    # Bilinear resampling is symmetric about the dot centre; perspective shifts a 5-pixel
    # square's centroid by far less than 0.1 px; OpenCV's fixed-point remap adds < 1/32 px.
    assert _match(found, _project_texture_points(cam, c_T_w, centres)).max() < 0.5


def test_rendered_area_equals_projected_quad_area():
    cam = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480)
    tex = np.full((200, 300), 255, np.uint8)
    c_T_w = _c_T_w(tex.shape, tilt=(20.0, 10.0), distance=0.6)
    img = render_plane(tex, cam, c_T_w, S)
    # The texture covers pixel edges -0.5 .. N - 0.5; bilinear interpolation against the
    # black border puts the 50 % level exactly there, so the summed coverage is the area.
    corners = _project_texture_points(cam, c_T_w, [(-0.5, -0.5), (299.5, -0.5), (299.5, 199.5), (-0.5, 199.5)])
    quad = cv2.contourArea(corners.astype(np.float32))
    assert img.sum() / 255.0 == pytest.approx(quad, rel=2e-3)


def test_distorted_render_undistorts_to_the_ideal_render():
    ideal = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480)
    lens = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480, dist=DIST)
    rng = np.random.default_rng(2)
    tex = cv2.GaussianBlur(rng.integers(0, 256, (300, 400), dtype=np.uint8), (0, 0), 3)
    c_T_w = _c_T_w(tex.shape, tilt=(10.0, 5.0), distance=0.35)
    straight = render_plane(tex, ideal, c_T_w, S).astype(float)
    undone = lens.undistort_image(render_plane(tex, lens, c_T_w, S)).astype(float)
    inner = (slice(60, -60), slice(80, -80))  # away from the borders the lens crops
    # Two bilinear resamplings of a smooth texture: a couple of gray levels on average.
    assert np.abs(undone[inner] - straight[inner]).mean() < 2.0


def test_colour_texture_background_and_supersampling():
    cam = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480)
    tex = np.zeros((100, 100, 3), np.uint8)
    tex[:] = (10, 200, 30)
    c_T_w = _c_T_w(tex.shape, distance=1.0)
    img = render_plane(tex, cam, c_T_w, S, background=(255, 0, 0))
    assert img.shape == (480, 640, 3)
    np.testing.assert_array_equal(img[240, 320], (10, 200, 30))
    np.testing.assert_array_equal(img[0, 0], (255, 0, 0))
    fine = render_plane(tex, cam, c_T_w, S, background=(255, 0, 0), supersample=3)
    assert fine.shape == img.shape
    np.testing.assert_array_equal(fine[240, 320], (10, 200, 30))


@pytest.mark.parametrize("dist", [(0.0,) * 5, DIST])
def test_texture_behind_the_camera_is_not_drawn(dist):
    cam = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480, dist=dist)
    tex = np.full((100, 100), 255, np.uint8)
    c_T_w = _c_T_w(tex.shape, distance=-0.5)  # the wall is behind the camera
    assert render_plane(tex, cam, c_T_w, S).max() == 0


def test_bad_input():
    cam = PinholeCamera(700.0, 700.0, 319.5, 239.5, 640, 480)
    with pytest.raises(ValueError, match="texture"):
        render_plane(np.zeros(10, np.uint8), cam, np.eye(4), S)
    with pytest.raises(ValueError, match="c_T_w"):
        wall_to_image_homography(cam, np.eye(3), S)


def _grazing_pose():
    """A 1 m square of floor 0.1 m below a camera looking along it, centred under the
    camera: its near half lies behind the camera (and a bare homography would draw that
    half, mirrored, in the top of the frame)."""
    R = _rot(90.0, 0.0)
    c_T_w = np.eye(4)
    c_T_w[:3, :3] = R
    c_T_w[:3, 3] = np.array([0.0, 0.1, 0.0]) - R @ np.array([0.5, 0.5, 0.0])
    return c_T_w


def test_grazing_view_draws_only_the_part_in_front():
    cam = PinholeCamera(400.0, 400.0, 159.5, 119.5, 320, 240)
    tex = np.full((1000, 1000), 255, np.uint8)
    c_T_w = _grazing_pose()
    img = render_plane(tex, cam, c_T_w, S)
    # Independent raster of the same wall: project a dense grid of texture points; those
    # behind the camera project to NaN and are dropped.
    g = np.arange(-0.5, 1000, 1.0)
    uv_tex = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    uv = _project_texture_points(cam, c_T_w, uv_tex)
    uv = uv[np.isfinite(uv).all(axis=1)]
    inside = (uv[:, 0] > -0.5) & (uv[:, 0] < 319.5) & (uv[:, 1] > -0.5) & (uv[:, 1] < 239.5)
    assert (~np.isfinite(_project_texture_points(cam, c_T_w, uv_tex))).any()  # part is behind
    hit = np.zeros(img.shape, bool)
    px = np.round(uv[inside]).astype(int)
    hit[px[:, 1], px[:, 0]] = True
    hit = cv2.dilate(hit.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # sampling gaps
    drawn = img > 127
    assert drawn.any() and (~drawn).any()
    assert np.mean(hit[drawn]) > 0.999  # nothing drawn where no front wall point lands


def test_texture_origin_at_zero_depth_gives_a_finite_homography():
    cam = PinholeCamera(400.0, 400.0, 159.5, 119.5, 320, 240)
    c_T_w = np.eye(4)
    c_T_w[:3, :3] = _rot(60.0, 0.0)
    c_T_w[:3, 3] = [-0.05, -0.1, 0.0]  # texture origin in the principal plane z = 0
    H = wall_to_image_homography(cam, c_T_w, S)
    assert np.isfinite(H).all()
    uv_tex = np.array([[50.0, 300.0], [10.0, 400.0]])
    mapped = cv2.perspectiveTransform(uv_tex.reshape(-1, 1, 2), H).reshape(-1, 2)
    np.testing.assert_allclose(mapped, _project_texture_points(cam, c_T_w, uv_tex), atol=1e-6)

"""Tests of the 3-D (PyBullet TinyRenderer) wall renderer."""

import cv2
import numpy as np
import pytest

from eyehand.datasets.synthetic import CrackTruth, SyntheticWall
from eyehand.datasets.walls_3d import _distortion_maps, generate_wall_3d, render_wall_3d
from eyehand.datasets.walls_3d_surface import crack_coverage
from eyehand.vision.camera import PinholeCamera

SMALL = dict(image_size=(640, 480), cols_visible=(5, 6), tilt_deg=(20.0, 25.0))


def _signed_distance(corners, shape):
    """Signed distance (px, > 0 inside) of every pixel centre to the polygon ``corners``."""
    poly = corners.astype(np.float32).reshape(-1, 1, 2)
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    return np.array(
        [cv2.pointPolygonTest(poly, (float(x), float(y)), True) for x, y in zip(xx.ravel(), yy.ravel())]
    ).reshape(shape)


def _tile_disagreement(render, index):
    """Where the segmentation and the GT face of tile ``index`` disagree: the distances to
    the GT edge of GT-face pixels missing from the label (``inside``) and of labelled
    pixels outside the GT face (``outside``)."""
    t = render.wall.tiles[index]
    x0, y0 = np.maximum(np.floor(t.corners.min(axis=0)).astype(int) - 6, 0)
    x1, y1 = np.ceil(t.corners.max(axis=0)).astype(int) + 7
    sub = render.labels[y0:y1, x0:x1] == index
    d = _signed_distance(t.corners - [x0, y0], sub.shape)
    return d[(d > 0) & ~sub], -d[(d <= 0) & sub]


@pytest.fixture(scope="module")
def flat_faces():
    # Relief 0.05 mm: the side faces project to < 0.05 px (0.05 mm * tan 25 deg at about
    # 1 px/mm), so the segmentation of each tile body is its front face alone.
    return render_wall_3d(11, with_labels=True, relief_mm=(0.05, 0.05), lens_k1=(0.0, 0.0), **SMALL)


def test_corners_match_tinyrenderer_segmentation(flat_faces):
    wall = flat_faces.wall
    checked = 0
    for i, t in enumerate(wall.tiles):
        if not t.fully_visible:
            continue
        inside, outside = _tile_disagreement(flat_faces, i)
        # A pixel centre on the wrong side of the projected edge must be within rasteriser
        # tie-breaking / float error of it; a half-pixel convention error would give 0.5.
        assert np.concatenate([inside, outside, [0]]).max() < 0.1, i
        checked += 1
    assert checked >= 12


def test_corners_include_lens_distortion():
    # k1 = 0.02 and the default relief (up to 2.5 mm). Budget inside the face: 0.5 px
    # for the nearest-neighbour remap of the labels through the distortion map, plus the
    # bow of a straight tile edge under k1, (1/8) l^2 * 6 k1 r f with edge length
    # l <= 0.25 and radius r <= 0.75 (normalised), f ~ 500 px: <= 0.5 px. Outside the face
    # the tile's side faces add at most relief * tan(view angle <= 25 + 33 deg) px/mm.
    r = render_wall_3d(5, with_labels=True, lens_k1=(0.02, 0.02), **SMALL)
    assert r.wall.camera.dist[0] == pytest.approx(0.02)
    checked = 0
    for i, t in enumerate(r.wall.tiles):
        if not t.fully_visible:
            continue
        inside, outside = _tile_disagreement(r, i)
        assert np.concatenate([inside, [0]]).max() < 1.0, i
        side = 2.5 * np.tan(np.radians(58)) * t.px_per_mm
        assert np.concatenate([outside, [0]]).max() < 1.0 + side, i
        checked += 1
    assert checked >= 12
    # The undistorted projection of a corner differs from the GT corner, so distortion is in.
    t = next(t for t in r.wall.tiles if t.fully_visible)
    ideal = PinholeCamera(*(getattr(r.wall.camera, k) for k in ("fx", "fy", "cx", "cy", "width", "height")))
    xy = r.wall.camera.normalized_from_pixels(t.corners)
    assert np.abs(ideal.pixels_from_normalized(xy) - t.corners).max() > 0.05


def test_distortion_map_matches_opencv_inverse_rectification():
    cam = PinholeCamera(520.0, 520.0, 322.0, 236.0, 640, 480, (-0.02, 0.0, 0.0, 0.0, 0.0))
    margin = 20
    mx, my = _distortion_maps(cam, margin)
    new_K = cam.K.copy()
    new_K[:2, 2] += margin
    ox, oy = cv2.initInverseRectificationMap(cam.K, np.asarray(cam.dist), np.eye(3), new_K, (640, 480), cv2.CV_32FC1)
    # Both iterate the same undistortion to float32 precision on coordinates < 700.
    assert np.abs(mx - ox).max() < 1e-2 and np.abs(my - oy).max() < 1e-2


def test_grout_brightness_follows_option(flat_faces):
    wall = flat_faces.wall
    gray = cv2.cvtColor(wall.image, cv2.COLOR_BGR2GRAY).astype(float)
    tile_mean = gray[flat_faces.labels >= 0].mean()
    grout_mean = gray[flat_faces.labels == -1].mean()
    assert (grout_mean < tile_mean) == wall.dark_grout
    tiny = dict(image_size=(320, 240), cols_visible=(3, 3))
    dark = generate_wall_3d(3, dark_grout_probability=1.0, **tiny)
    light = generate_wall_3d(3, dark_grout_probability=0.0, **tiny)
    assert dark.dark_grout and not light.dark_grout


def test_same_seed_same_wall_other_seed_other_wall():
    a = generate_wall_3d(7, image_size=(320, 240), cols_visible=(3, 4))
    b = generate_wall_3d(7, image_size=(320, 240), cols_visible=(3, 4))
    c = generate_wall_3d(8, image_size=(320, 240), cols_visible=(3, 4))
    assert isinstance(a, SyntheticWall)
    assert a.jpeg_bytes == b.jpeg_bytes and np.array_equal(a.crack_mask, b.crack_mask)
    assert [t.to_dict() for t in a.tiles] == [t.to_dict() for t in b.tiles]
    assert a.jpeg_bytes != c.jpeg_bytes


@pytest.fixture(scope="module")
def cracked():
    # Fronto-parallel, no lens distortion: the image is a similarity of the wall, so one
    # px_per_mm holds over each face and areas convert exactly.
    return generate_wall_3d(
        2, image_size=(640, 480), tilt_deg=(0, 0), roll_deg=(0, 0), lens_k1=(0, 0),
        crack_probability=1.0, cols_visible=(3, 3), crack_width_px=(2.5, 5.0),
    )


def test_crack_mask_area_matches_length_times_width(cracked):
    ratios = []
    for t in cracked.tiles:
        if t.crack is None:
            continue
        face = np.zeros(cracked.crack_mask.shape, np.uint8)
        cv2.fillConvexPoly(face, np.round(t.corners).astype(np.int32), 1)
        area_mm2 = (cracked.crack_mask & (face > 0)).sum() / t.px_per_mm**2
        ratios.append(area_mm2 / (t.crack.length_mm * t.crack.mean_width_mm))
    assert len(ratios) >= 6
    # A band of length L and mean width w has area L*w plus round end caps (+pi w^2/8 per
    # end, < 3 % here) minus overlaps at branch forks and fractal kinks (a few %); the
    # 0.5-coverage threshold is unbiased on straight edges. So each ratio is near 1 and
    # their median is within 3 %.
    assert all(0.85 < r < 1.10 for r in ratios), ratios
    assert abs(np.median(ratios) - 1.0) < 0.03


def test_crack_mask_width_matches_truth(cracked):
    checked = 0
    for t in cracked.tiles:
        if t.crack is None or len(t.crack.branches) != 1:
            continue  # forks are wider than either arm; compare single lines only
        face = np.zeros(cracked.crack_mask.shape, np.uint8)
        cv2.fillConvexPoly(face, np.round(t.corners).astype(np.int32), 1)
        m = (cracked.crack_mask & (face > 0)).astype(np.uint8)
        dt = cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        # The centre pixel of a band w px wide is w/2 + 0.5 from the nearest outside pixel
        # centre; pixel quantisation of the band's edges leaves +-1 px on w.
        assert 2 * dt.max() - 1 == pytest.approx(t.crack.max_width_mm * t.px_per_mm, abs=1.0)
        checked += 1
    assert checked >= 1


def test_crack_pixels_lie_in_cracked_faces_and_are_dark(cracked):
    faces = np.zeros(cracked.crack_mask.shape, np.uint8)
    for t in cracked.tiles:
        if t.crack is not None:
            cv2.fillConvexPoly(faces, np.round(t.corners).astype(np.int32), 1)
    assert cracked.crack_mask.any()
    assert not (cracked.crack_mask & (faces == 0)).any()
    gray = cv2.cvtColor(cracked.image, cv2.COLOR_BGR2GRAY).astype(float)
    sound = (faces > 0) & ~cv2.dilate(cracked.crack_mask.astype(np.uint8), np.ones((7, 7))).astype(bool)
    assert gray[cracked.crack_mask].mean() < gray[sound].mean() - 10


def test_straight_band_coverage_has_exact_area():
    # A straight band of width w and length L covers L*w + pi w^2 / 4 (two half-disc caps).
    p = np.array([[10.0, 20.3], [90.0, 37.1]])
    length = float(np.linalg.norm(p[1] - p[0]))
    for w in (1.0, 2.0, 4.0):
        crack = CrackTruth((p,), (np.array([w, w]),), length, w, w)
        cov = crack_coverage(crack, (60, 100), texels_per_mm=1.0)
        # Residual: 1/16 px vertex rounding and 1/4-px canvas quantisation of the outline.
        assert cov.sum() == pytest.approx(length * w + np.pi * w * w / 4, rel=0.03)


def test_bad_options_raise():
    with pytest.raises(TypeError, match="unknown option"):
        generate_wall_3d(0, colour="red")
    with pytest.raises(ValueError, match="crack_probability"):
        generate_wall_3d(0, crack_probability=1.5)


def test_crack_mask_sits_on_the_rendered_crack(cracked):
    # The mask comes from the texture coverage through the face homography, the photo
    # from TinyRenderer sampling the same texture: if the two disagreed by a pixel, a
    # shifted mask would cover darker pixels than the mask itself.
    gray = cv2.cvtColor(cracked.image, cv2.COLOR_BGR2GRAY).astype(float)
    for t in cracked.tiles:
        if t.crack is None:
            continue
        face = np.zeros(gray.shape, np.uint8)
        cv2.fillConvexPoly(face, np.round(t.corners).astype(np.int32), 1)
        inner = cv2.erode(face, np.ones((9, 9))) > 0
        dark = np.clip(np.median(gray[inner]) - gray, 0, None) * inner
        m = cracked.crack_mask & inner
        at_zero = dark[m].mean()
        shifted = [dark[np.roll(m, (dy, dx), axis=(0, 1))].mean()
                   for dx in range(-2, 3) for dy in range(-2, 3) if (dx, dy) != (0, 0)]
        assert at_zero > 0.95 * max(shifted)

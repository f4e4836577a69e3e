import math

import numpy as np
import pytest

from eyehand.datasets.balls import blurred_ball_frame, make_background, overhead_camera
from eyehand.juggle.tracker import TrackerConfig, blur_robust_radius, calibrate_radius_bias, detect_balls


def test_capsule_radius_closed_form():
    for r, L in [(10.0, 0.0), (8.0, 8.0), (5.0, 20.0)]:
        area = math.pi * r * r + 2 * r * L
        rr, LL = blur_robust_radius(area, r + L / 2)
        assert rr == pytest.approx(r, rel=1e-12) and LL == pytest.approx(L, abs=1e-9)


@pytest.fixture(scope="module")
def calibrated():
    rng = np.random.default_rng(7)
    frames, radii = [], []
    for i in range(40):
        r = rng.uniform(5, 30)
        img, _ = blurred_ball_frame(rng.uniform(60, 580), rng.uniform(60, 420), r, rng.uniform(0, 12),
                                    angle=rng.uniform(0, np.pi), seed=1000 + i)
        frames.append(img)
        radii.append(r)
    return calibrate_radius_bias(frames, radii)


def test_centre_and_radius_at_8px_blur(calibrated):
    # held-out frames (other seeds, positions, angles) with clutter in the background
    rng = np.random.default_rng(11)
    cerr, rerr = [], []
    for i in range(30):
        r, u, v = rng.uniform(6, 25), rng.uniform(60, 580), rng.uniform(60, 420)
        img, _ = blurred_ball_frame(u, v, r, 8.0, angle=rng.uniform(0, np.pi), seed=i,
                                    background=make_background(seed=i))
        d = detect_balls(img, calibrated)
        assert d, f"no ball found in frame {i}"
        cerr.append(math.dist(d[0].centre, (u, v)))
        rerr.append(d[0].radius - r)
    assert max(cerr) <= 1.0
    # mean bias over 30 frames; per-frame scatter ~0.1 px gives a standard error ~0.02 px
    assert abs(np.mean(rerr)) <= 0.3


def test_depth_from_radius(calibrated):
    cam, _ = overhead_camera()
    rng = np.random.default_rng(3)
    rel = []
    for i in range(10):
        img, truth = blurred_ball_frame(rng.uniform(100, 500), rng.uniform(100, 380), 12.0, 0.0, seed=i)
        d = detect_balls(img, calibrated, camera=cam)[0]
        assert d.c_P[2] == pytest.approx(d.depth)
        rel.append(d.depth / truth["depth"] - 1)
    # Z = f R / r. The capsule solution amplifies the enclosing circle's pixelisation
    # (std 0.02-0.03 px at sub-pixel centres) by |dr/dR_e| = 4 / (4 - 2(4 - π)) = 1.75 at
    # L = 0; a ball centred exactly on a pixel centre is the worst case (~0.3 px, 2.5 %).
    assert abs(np.mean(rel)) < 0.01 and np.max(np.abs(rel)) < 0.03


def test_clutter_is_rejected():
    bg = make_background(clutter=15, seed=5)
    assert detect_balls(bg, TrackerConfig()) == []


def test_roi_mode_finds_the_same_ball(calibrated):
    img, _ = blurred_ball_frame(200.2, 150.7, 9.0, 4.0, seed=4)
    full = detect_balls(img, calibrated)[0]
    roi = detect_balls(img, calibrated, rois=[(180, 130, 40, 40)])[0]
    assert roi.centre == pytest.approx(full.centre)
    with pytest.raises(ValueError, match="bgr"):
        detect_balls(np.zeros((4, 4), np.uint8))

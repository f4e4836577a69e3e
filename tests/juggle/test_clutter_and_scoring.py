"""Ball-coloured clutter in the scene, the radius-bias calibration on filmed tosses, the
EKF's trust in a partly hidden ball, and the path-based scoring of a catch prediction."""

import math

import cv2
import numpy as np
import pytest

from eyehand.datasets.balls import ORANGE_BGR, BallRenderer, make_background, overhead_camera
from eyehand.juggle.calibration import calibrated_tracker, toss_frames
from eyehand.juggle.config import BallConfig
from eyehand.juggle.estimator import FlightEKF
from eyehand.juggle.sim import closest_pass
from eyehand.juggle.tracker import TrackerConfig, associate, clutter_mask, detect_balls

CAM, C_T_W = overhead_camera()
Z = 0.45  # ball height, m: the apex region, where the balls cross the image centre


def _scene_with_bar():
    """A plain background with one ball-coloured bar across the image centre (the report's
    'background object of the ball's colour')."""
    bg = make_background(seed=3)
    cv2.rectangle(bg, (280, 236), (400, 250), tuple(int(c) for c in ORANGE_BGR), -1)
    return bg


def _world_at(u, v):
    """The world point at height Z that images at pixel (u, v) (camera looks straight down)."""
    depth = C_T_W[2, 3] - Z
    return np.array([(u - CAM.cx) * depth / CAM.fx, -(v - CAM.cy) * depth / CAM.fy, Z])


@pytest.fixture(scope="module")
def bar_scene():
    bg = _scene_with_bar()
    return bg, clutter_mask(bg), BallRenderer(CAM, C_T_W, bg, noise_sigma=2.0, seed=1)


def test_clutter_mask_covers_the_bar_and_nothing_else(bar_scene):
    bg, mask, _ = bar_scene
    assert mask[236:251, 280:401].min() == 255
    # grown by 2 px, no further
    assert mask[233, 340] == 0 and mask[234, 340] == 255 and mask[253, 340] == 0
    assert mask[:, :270].max() == 0 and mask[:220].max() == 0


@pytest.mark.parametrize("dv", [-14, -6, 0, 6, 14])
def test_a_ball_over_the_bar_is_found_within_a_pixel(bar_scene, dv):
    # the ball's true image disc from the renderer's own projection; without the mask the
    # bar and the ball make one bar-shaped blob that is not a ball
    _, mask, ren = bar_scene
    p = _world_at(340, 243 + dv)
    img = ren.render([p[None]])
    uv, r = ren.image_disc(p[None])
    roi = [(int(uv[0, 0]) - 45, int(uv[0, 1]) - 45, 90, 90)]
    plain = detect_balls(img, TrackerConfig(), rois=roi)
    assert not plain or math.dist(plain[0].centre, uv[0]) > 1.0
    d = detect_balls(img, TrackerConfig(), rois=roi, clutter=mask)
    assert len(d) == 1 and d[0].occluded
    assert math.dist(d[0].centre, uv[0]) < 1.0
    assert abs(d[0].radius - r[0]) < 0.5


def test_the_bar_alone_is_not_a_ball_and_a_clear_ball_is_measured_as_usual(bar_scene):
    bg, mask, ren = bar_scene
    assert detect_balls(bg, TrackerConfig(), clutter=mask) == []
    p = _world_at(150, 400)
    img = ren.render([p[None]])
    uv, _ = ren.image_disc(p[None])
    with_mask = detect_balls(img, TrackerConfig(), clutter=mask)
    without = detect_balls(img, TrackerConfig())
    assert len(with_mask) == 1 and not with_mask[0].occluded
    assert with_mask[0].centre == pytest.approx(without[0].centre) and with_mask[0].radius == without[0].radius
    assert math.dist(with_mask[0].centre, uv[0]) < 0.5


def test_associate_reports_the_occlusion(bar_scene):
    _, mask, ren = bar_scene
    p = _world_at(340, 243)
    img = ren.render([p[None]])
    ekf = FlightEKF(CAM, C_T_W, BallConfig().k)
    ekf.start(0.0, p, (0, 0, 0), (0, 0))
    out = associate(img, [("a", ekf.measurement()[0], ekf.gate)], TrackerConfig(), camera=CAM, clutter=mask)
    assert set(out) == {"a"} and out["a"][3] is True


def test_an_occluded_detection_moves_the_filter_less():
    p = np.array([0.05, 0.02, 0.4])
    moves = []
    for occluded in (False, True):
        ekf = FlightEKF(CAM, C_T_W, BallConfig().k)
        ekf.start(0.0, p, (0, 0, 0), (0, 0), sigma_p=0.02)
        z, _ = ekf.measurement()
        ekf.update(0.0, z + np.array([2.0, 0.0, 0.5]), occluded=occluded)
        moves.append(np.linalg.norm(ekf.x[:3] - p))
    assert moves[1] < 0.5 * moves[0]


def test_toss_frames_radii_are_the_renderers_projection():
    ren = BallRenderer(CAM, C_T_W, make_background(seed=0), noise_sigma=0.0)
    frames, radii = toss_frames(ren, BallConfig(), exposure=0.008, phases=1,
                                tosses=[((0.0, 0.0, 0.5), (0.0, 0.0, 0.0))])
    # a drop from rest at 0.5 m: frame k's mid-exposure time is (k + 1) / 30 s − 4 ms; for
    # the first frames drag is negligible, z = 0.5 − g t² / 2, r = f R / (H − z)
    for k in range(3):
        t = 0.008 + k / 30 - 0.004
        z = 0.5 - 0.5 * 9.81 * t * t
        assert radii[k] == pytest.approx(CAM.fx * 0.02 / (C_T_W[2, 3] - z), rel=2e-3)
    assert len(frames) == len(radii) and frames[0].shape == (CAM.height, CAM.width, 3)


def test_calibration_on_tosses_removes_the_blur_bias():
    # the bias of the raw detector on blurred flight frames, before and after: measured on
    # held-out throws (other launches) against the renderer's true radius
    ren = BallRenderer(CAM, C_T_W, make_background(seed=5), noise_sigma=2.0, seed=2)
    ball = BallConfig()
    held = [((0.25, 0.02, 0.0), (-0.6, 0.1, 3.0)), ((-0.2, -0.03, 0.05), (0.5, -0.1, 2.8))]
    frames, radii = toss_frames(ren, ball, exposure=0.008, tosses=held, phases=2)
    cal = calibrated_tracker(ren, ball, exposure=0.008)

    def bias(cfg):
        e = [d[0].radius - r for img, r in zip(frames, radii) if (d := detect_balls(img, cfg))]
        return abs(float(np.mean(e)))
    raw, fitted = bias(TrackerConfig()), bias(cal)
    assert raw > 0.05 and fitted < 0.5 * raw


def test_closest_pass_by_hand():
    # a straight path along x at 1 m/s through (0, 0, 0) at t = 0
    path = [(t, (t, 0.0, 0.0)) for t in np.linspace(-0.1, 0.1, 21)]
    d, dt = closest_pass(path, (0.03, 0.004, -0.003), 0.025)
    assert d == pytest.approx(0.005, abs=1e-12)
    assert dt == pytest.approx(0.025 - 0.03, abs=1e-12)  # 5 ms early
    # between samples, and off the end
    d, dt = closest_pass(path, (0.0123, 0.0, 0.002), 0.0123)
    assert d == pytest.approx(0.002, abs=1e-12) and dt == pytest.approx(0.0, abs=1e-12)
    d, _ = closest_pass(path, (0.2, 0.0, 0.0), 0.2)
    assert d == pytest.approx(0.1, abs=1e-12)


def test_side_camera_pose_by_hand():
    from eyehand.datasets.balls import side_camera

    cam, T = side_camera(distance=1.0, height=0.2)
    ren = BallRenderer(cam, T, make_background(seed=0))
    # level with the camera, 1 m in front of it and 0.1 m to its right (world +x)
    uv, r = ren.image_disc(np.array([[0.1, 0.0, 0.2]]))
    assert uv[0] == pytest.approx([cam.cx + cam.fx * 0.1, cam.cy]) and r[0] == pytest.approx(cam.fx * 0.02)
    # higher in the world is higher in the image (smaller v); nearer is bigger
    uv2, r2 = ren.image_disc(np.array([[0.0, -0.2, 0.4]]))
    assert uv2[0, 1] < cam.cy and r2[0] == pytest.approx(cam.fx * 0.02 / 0.8)


def test_a_side_view_pins_the_height_the_overhead_radius_cannot():
    from eyehand.datasets.balls import side_camera

    # exact measurements. The overhead radius measures height only to
    # σ_r Z² / (f R) ≈ 0.3 × 0.82² / (628 × 0.02) ≈ 16 mm. The side camera's v measures
    # (z − h) / (y + d), so with y from the overhead centre (σ_px Z / f ≈ 0.5 mm) it gives
    # z to about σ_px d / f ≈ 0.35 px × 1 m / 628 px ≈ 0.6 mm
    side = side_camera(distance=1.0, height=0.2)
    p = np.array([0.05, 0.0, 0.45])
    sd_z = []
    for views in ((0,), (0, 1)):
        ekf = FlightEKF(CAM, C_T_W, BallConfig().k, more_views=[side])
        ekf.start(0.0, p, (0, 0, 0), (0, 0), sigma_p=0.05)
        for view in views:
            ekf.update(0.0, ekf.measurement(view=view)[0], view=view)
        sd_z.append(math.sqrt(ekf.P[2, 2]))
    assert 0.008 < sd_z[0] < 0.03 and sd_z[1] < 0.001

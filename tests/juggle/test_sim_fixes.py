"""The drop fixes: hold without hunting, one plane per ball, track association, the
least-norm run-to-run step, the drop classifier."""

import math

import numpy as np
import pytest

from eyehand.datasets.balls import BallRenderer, make_background, overhead_camera
from eyehand.juggle.config import JugglerConfig
from eyehand.juggle.estimator import FlightEKF
from eyehand.juggle.planner import RunToRun
from eyehand.juggle.sim import Flight, _Axis, classify_drop
from eyehand.juggle.sim_world import JugglerWorld
from eyehand.juggle.tracker import TrackerConfig, associate
from eyehand.juggle.identify import AxisIdentification, Identification

CFG = JugglerConfig()


def _ident(cfg):
    # the true parameters as an identification (the controller then models the plant exactly)
    def axis(a):
        s = a.amp_gain * a.volts_per_code
        i = a.amp_offset - s * a.code_zero
        return AxisIdentification(a.name, s, i, s, i, a.F_v, a.F_c, a.J_eff, (a.F_v,) * 2,
                                  (a.F_c,) * 2, a.F_v, a.F_c, a.J_eff, ())
    return Identification(axis(cfg.tilt), axis(cfg.pan))


@pytest.mark.parametrize("name", ["pan", "tilt"])
def test_axis_holds_still_after_a_move(name):
    # a slow move then a constant reference: inside two encoder counts the axis gets no
    # torque, so Coulomb friction stops it and stiction (F_s > 0 torque) keeps it stopped:
    # the velocity is then exactly zero rather than a stick-slip limit cycle
    ax_cfg = getattr(CFG, name)
    ax = _Axis(ax_cfg, getattr(_ident(CFG), name), 0.1)
    omega = []
    for i in range(1500):
        moving = 300 <= i < 700
        r = 0.1 + (0.05 * (min(i, 700) - 300) * 1e-3 if i >= 300 else 0.0)
        ax.step(r, 0.05 if moving else 0.0, 0.0)
        omega.append(ax.plant.omega)
    count = 2 * math.pi / ax_cfg.encoder_counts
    assert np.all(np.asarray(omega[1000:]) == 0.0)
    assert abs(ax.plant.theta - 0.12) < 2 * count + 1e-9


def test_run_to_run_least_norm_corrects_landing_only():
    # only (radial, lateral) are corrected: with e = J (u - u*) the least-norm step drives
    # J[:2] (offset - bias) to zero at rate (1 - γ) and leaves the null-space component alone
    J = np.array([[3.0, 0.07, 0.0], [0.0, 0.0, 0.3], [-0.07, 0.05, 0.0]])
    r = RunToRun(gamma=0.5, max_step=(1, 1, 1))
    bias = np.array([0.01, -0.3, 0.02])
    for _ in range(20):
        e = J @ (r.offset_for("A0") - bias)
        r.update("A0", J[:2], e[:2])
    np.testing.assert_allclose(J[:2] @ (r.offset["A0"] - bias), 0.0, atol=1e-6 * 0.5**-1)
    # the learned change is orthogonal to J[:2]'s null space (least norm)
    null = np.linalg.svd(J[:2])[2][-1]
    assert abs(r.offset["A0"] @ null) < 1e-9
    assert np.all(r.offset_for("B1") == 0.0)


def _frame(points):
    cam, c_T_w = overhead_camera(CFG.arm.camera_height)
    bg = make_background(cam.width, cam.height, clutter=0, seed=0)
    ren = BallRenderer(cam, c_T_w, bg, radius=0.02, noise_sigma=0.0, seed=0)
    img = ren.render([np.array([p, p]) for p in points])
    return cam, c_T_w, img


def _track(cam, c_T_w, p):
    ekf = FlightEKF(cam, c_T_w, CFG.ball.k)
    ekf.start(0.0, p, (0, 0, 0), (0, 0), sigma_p=0.01)
    return ekf


def test_association_gives_each_ball_its_own_blob():
    a, b = np.array([0.10, 0.0, 0.4]), np.array([0.10, 0.09, 0.4])  # 9 cm apart
    cam, c_T_w, img = _frame([a, b])
    # both filters predict a point 2 cm from their ball, toward the other one: each still
    # gets its own ball and they do not share one
    ea, eb = _track(cam, c_T_w, a + [0, 0.02, 0]), _track(cam, c_T_w, b - [0, 0.02, 0])
    out = associate(img, [("a", ea.measurement()[0], ea.gate), ("b", eb.measurement()[0], eb.gate)],
                    TrackerConfig(), camera=cam)
    za, zb = _track(cam, c_T_w, a).measurement()[0], _track(cam, c_T_w, b).measurement()[0]
    assert math.dist(out["a"][:2], za[:2]) < 1.0 and math.dist(out["b"][:2], zb[:2]) < 1.0


def test_association_coasts_when_the_balls_overlap():
    a, b = np.array([0.10, 0.0, 0.4]), np.array([0.10, 0.03, 0.4])  # 3 cm: one merged blob
    cam, c_T_w, img = _frame([a, b])
    ea, eb = _track(cam, c_T_w, a), _track(cam, c_T_w, b)
    out = associate(img, [("a", ea.measurement()[0], ea.gate), ("b", eb.measurement()[0], eb.gate)],
                    TrackerConfig(), camera=cam)
    assert out == {}
    # the merged blob's centre is ~1.5 cm off either ball: outside a tight gate, so it
    # would be rejected anyway; a ball alone in the frame is found by the same track
    _, _, alone = _frame([a])
    assert set(associate(alone, [("a", ea.measurement()[0], ea.gate)], TrackerConfig(), camera=cam)) == {"a"}


def test_touching_balls_is_a_contact_test():
    w = JugglerWorld(CFG.arm, CFG.ball, 2)
    try:
        w.place_ball(0, (1.0, 1.0, 1.0))
        w.place_ball(1, (1.0, 1.0 + 0.0399, 1.0))
        w.step((0, 0, 0))
        assert w.touching_balls()
        w.place_ball(1, (1.0, 1.2, 1.0))
        w.step((0, 0, 0))
        assert not w.touching_balls()
    finally:
        w.close()


def test_classify_drop_order():
    f = Flight(0, 0, "A", "B", 0.0, "throw")
    assert classify_drop(f, 0.05) == "no prediction"
    f.final_error = 0.004
    assert classify_drop(f, 0.05) == "cup not there"
    f.t_contact, f.contact_gap = 1.0, 0.08
    assert classify_drop(f, 0.05) == "rim hit"
    f.contact_gap = 0.01
    assert classify_drop(f, 0.05) == "bounce-out"
    f.final_error = 0.04
    assert classify_drop(f, 0.05) == "wrong catch point"
    f.swaps = 1
    assert classify_drop(f, 0.05) == "tracker swap"
    f.ball_hit = True
    assert classify_drop(f, 0.05) == "ball-ball collision"

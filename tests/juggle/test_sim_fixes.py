"""The drop fixes: hold without hunting, one plane per ball, track association, the
least-norm run-to-run step, the drop classifier."""

import math

import numpy as np
import pytest

from eyehand.datasets.balls import BallRenderer, make_background, overhead_camera
from eyehand.juggle.config import JugglerConfig
from eyehand.juggle.estimator import FlightEKF, predict_plane, rk4_step
from eyehand.juggle.planner import RunToRun, ThrowModel, ThrowTarget, release_state
from eyehand.juggle.sim import PAN_SPIN, Flight, SimConfig, _Axis, _pan_profile, classify_drop
from eyehand.juggle.sim_world import JugglerWorld
from eyehand.juggle.tracker import TrackerConfig, associate
from eyehand.juggle.identify import exact_identification

CFG = JugglerConfig()


@pytest.mark.parametrize("name", ["pan", "tilt"])
def test_axis_holds_still_after_a_move(name):
    # a slow move then a constant reference: inside two encoder counts the axis gets no
    # torque, so Coulomb friction stops it and stiction (F_s > 0 torque) keeps it stopped:
    # the velocity is then exactly zero rather than a stick-slip limit cycle
    ax_cfg = getattr(CFG, name)
    ax = _Axis(ax_cfg, getattr(exact_identification(CFG), name), 0.1)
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
    # a prediction 40 mm off: a ball that met the rim was missed for it, a ball that came
    # down inside the opening and left was not
    f.final_error = 0.04
    assert classify_drop(f, 0.05) == "bounce-out"
    f.contact_gap = 0.08
    assert classify_drop(f, 0.05) == "wrong catch point"
    # a path that passed 31 mm from every reachable seat: out of reach at 30 mm capture,
    # not when the capture is wider (or unknown)
    f.seat_miss = 0.031
    assert classify_drop(f, 0.05, 0.03) == "out of reach"
    assert classify_drop(f, 0.05, 0.035) == classify_drop(f, 0.05) == "wrong catch point"
    f.swaps = 1
    assert classify_drop(f, 0.05) == "tracker swap"
    f.ball_hit = True
    assert classify_drop(f, 0.05) == "ball-ball collision"


def test_release_with_pan_rate_adds_sideways_speed():
    th, w, w_pan, phi = 0.2, 14.0, 0.3, 0.1
    p, v = release_state((th, w, w_pan), 0.3, phi_release=phi)
    p0, v0 = release_state((th, w, phi), 0.3)
    np.testing.assert_allclose(p, p0)
    side = np.array([-math.sin(phi), math.cos(phi), 0.0])
    # the pan moves the cup centre sideways at L cos θ ω_pan
    assert (v - v0) @ side == pytest.approx(0.3 * math.cos(th) * w_pan)
    np.testing.assert_allclose(v - v0, ((v - v0) @ side) * side, atol=1e-15)


def test_parallel_plane_throw_keeps_its_side():
    # cup A, arm panned +7.5°, throws to cup B panned −7.5°: both at y = +L cos θ sin 7.5°
    L, sep, th_c = 0.3, math.radians(7.5), math.radians(-12)
    m = ThrowModel(L, CFG.ball.k)
    tgt = ThrowTarget(th_c, math.pi - sep, 0.86, 0.0, phi_release=sep)
    u, _ = m.solve(tgt, [math.radians(10), 14.6, 0.0], iters=12)
    assert np.max(np.abs(m.error(u, tgt))) < 1e-6
    p, v = release_state(u, L, tgt.phi_release)
    c = predict_plane(0.0, np.concatenate([p, v]), L * math.sin(th_c), m.k)
    # it lands on the catching cup's seat line, y = L cos θ_c sin(sep) ...
    assert c.p[1] == pytest.approx(L * math.cos(th_c) * math.sin(sep), abs=1e-6)
    # ... and all along the flight it stays within L sin(sep) |cos θ_r − cos θ_c| (the two
    # seats' offset, ~1 mm) of that line; a throw in the plane through the pivot would
    # cross 2 L sin(sep) = 78 mm sideways, through the other ball's plane
    s_, ys = tuple(np.concatenate([p, v])), []
    while s_[2] > L * math.sin(th_c):
        s_ = rk4_step(s_, 1e-3, m.k, 9.81, 0.0, 0.0)
        ys.append(s_[1])
    band = L * math.sin(sep) * abs(math.cos(u[0]) - math.cos(th_c))
    assert np.max(np.abs(np.asarray(ys) - c.p[1])) <= band + 1e-4


def test_pan_profile_is_continuous_and_releases_at_the_pan_rate():
    throw = {"w_pan": 0.3, "D_pan": 0.04, "t_rel": 1.0, "t_stop": 1.03, "phi": 0.13,
             "phi_start": 0.13 - 0.3 * (0.04 + 0.5 * PAN_SPIN)}
    assert _pan_profile(throw, 1.0 - 0.04 - PAN_SPIN - 1e-3) is None
    ts = np.arange(1.0 - 0.04 - PAN_SPIN + 1e-9, 1.03, 1e-4)
    prof = np.array([_pan_profile(throw, t) for t in ts])
    assert prof[0, 0] == pytest.approx(throw["phi_start"]) and prof[0, 1] == pytest.approx(0.0, abs=1e-7)
    # angle and rate continuous (steps bounded by rate·dt and accel·dt)
    assert np.max(np.abs(np.diff(prof[:, 0]))) < 0.31 * 1e-4 + 1e-12
    assert np.max(np.abs(np.diff(prof[:, 1]))) < 10.01 * 1e-4 + 1e-12
    at_release = _pan_profile(throw, 1.0)
    assert at_release[0] == pytest.approx(0.13) and at_release[1] == pytest.approx(0.3)
    assert _pan_profile(throw, 1.03)[1] == pytest.approx(0.0, abs=1e-12)


def _sim_for_planning():
    from eyehand.juggle.sim import JuggleSim, SimConfig
    return JuggleSim(SimConfig(duration=1.0), seed=0, cfg=CFG, ident=exact_identification(CFG))


def test_windup_from_below_starts_where_the_cup_is():
    s = _sim_for_planning()
    u = (0.30, 10.6, 0.4)
    # nominal: constant throw_accel a from θ_s = θ_r − ω²/(2a), lasting 2(θ_r − θ_s)/ω = ω/a
    a = s.sim.throw_accel
    th_s, D = s._windup(u, th_now=0.29)
    assert th_s == pytest.approx(0.30 - 10.6**2 / (2 * a)) and D == pytest.approx(10.6 / a)
    # a cup already below θ_s swings from where it is: same release angle and rate, a
    # longer windup at the lower constant acceleration ω / D = ω² / (2 (θ_r − θ_now))
    th_s, D = s._windup(u, th_now=-0.21)
    assert th_s == -0.21
    assert 10.6 / D == pytest.approx(10.6**2 / (2 * (0.30 + 0.21)))
    assert 10.6 / D < a


def test_release_where_caught_spins_the_pan_up_from_the_cup():
    # cup B caught ball 0 4° off its plane and 3° below the nominal catch: the throw is
    # planned so that the pan profile starts exactly there (no swing with the ball seated)
    # and the planner's model still lands the ball on cup A's seat
    from eyehand.juggle.planner import wrap
    s = _sim_for_planning()
    tgt0 = s._target("B", 0)
    cup_now = (wrap(tgt0.phi_release + math.radians(4.0)), s.catch_theta - math.radians(3.0))
    u_prev = {k: np.array([math.radians(10.0), 14.6, 0.0]) for k in ("A0", "A1", "B0", "B1")}
    for _ in range(3):  # warm starts, as in the run
        u, J, tgt = s._plan("B", 0, u_prev, cup_now)
    _, D = s._windup(u, cup_now[1])
    phi_start = tgt.phi_release - u[2] * (D + 0.5 * PAN_SPIN)
    assert abs(wrap(phi_start - cup_now[0])) < 2e-3
    assert tgt.phi_c == tgt0.phi_c and tgt.theta_c == tgt0.theta_c
    assert np.max(np.abs(s.model.error(u, tgt)[:2])) < 1e-3


def _ramp_tracking(wn, rate=0.45):
    """Pan-axis rate error while tracking a constant-rate reference (the pan at a release)
    after a 60 ms spin-up from rest, and the position error, sampled 30–70 ms into it."""
    ax = _Axis(CFG.pan, exact_identification(CFG).pan, 0.0, wn)
    w_err, th_err = [], []
    for i in range(300):
        t = i * 1e-3
        if t < 0.1:
            r, rd, rdd = 0.0, 0.0, 0.0
        elif t < 0.16:
            s = t - 0.1
            r, rd, rdd = 0.5 * rate / 0.06 * s * s, rate * s / 0.06, rate / 0.06
        else:
            r, rd, rdd = 0.03 * rate + rate * (t - 0.16), rate, 0.0
        ax.step(r, rd, rdd)
        if 0.19 < t < 0.23:
            w_err.append(ax.plant.omega - rate)
            th_err.append(r - ax.plant.theta)
    return np.asarray(w_err), np.asarray(th_err)


def test_juggling_gains_cut_the_rate_ripple_at_release():
    # the spec table's pan PID (ω 150 rad/s) turns the encoder's 1.5 mrad steps into joint
    # rate ripple; the juggler's ω 40, with the same feedforward, still tracks within a few
    # counts but with well under half the ripple
    stiff, _ = _ramp_tracking(None)
    soft, th = _ramp_tracking(SimConfig().pan_wn)
    assert soft.std() < 0.5 * stiff.std()
    assert abs(soft.mean()) < 0.02
    assert np.sqrt(np.mean(th**2)) < 3 * 2 * math.pi / CFG.pan.encoder_counts


def test_sim_rejects_a_non_positive_loop_frequency():
    with pytest.raises(ValueError, match="pan_wn"):
        SimConfig(pan_wn=0.0)

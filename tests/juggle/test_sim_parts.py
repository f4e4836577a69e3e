import math

import numpy as np
import pytest

from eyehand.datasets.balls import overhead_camera
from eyehand.juggle.config import ArmConfig, BallConfig
from eyehand.juggle.estimator import FlightEKF, predict_crossing, predict_plane
from eyehand.juggle.flight import simulate
from eyehand.juggle.planner import (RunToRun, ThrowModel, ThrowTarget, arm_angles, release_state,
                                    virtual_angles)
from eyehand.juggle.sim_world import JugglerWorld, calibrate_restitution, measure_restitution
from eyehand.juggle.wind import Wind, WindConfig

K = BallConfig().k


def test_crossing_matches_dense_integration():
    s0 = (-0.28, 0.0, 0.5, 0.0, 0.0, 0.0)
    c = predict_crossing(0.0, s0, 0.3, K)
    tr = simulate(s0[:3], s0[3:], 1.0, method="rk4", dt=1e-4)
    r = np.linalg.norm(tr.p, axis=1)
    i = np.nonzero((r[:-1] < 0.3) & (r[1:] >= 0.3))[0][0]
    assert c.t == pytest.approx(tr.t[i], abs=2e-4)
    # below the horizon: z = -sqrt(L^2 - rho^2)
    assert c.p[2] == pytest.approx(-math.sqrt(0.09 - 0.28**2), abs=1e-4)
    p = predict_plane(0.0, s0, 0.0, K)
    assert p.p[2] == pytest.approx(0.0, abs=1e-12) and p.t < c.t


def test_ekf_converges_on_synthetic_pixels():
    cam, c_T_w = overhead_camera()
    p0, v0 = np.array([0.29, 0.02, 0.05]), np.array([-0.75, 0.05, 4.3])
    wind = np.array([0.4, -0.2, 0.0])
    tr = simulate(p0, v0, 0.8, method="rk4", dt=1e-3, wind=wind)
    ekf = FlightEKF(cam, c_T_w, K)
    ekf.start(0.0, p0 + [0.005, -0.005, 0.005], v0 + [0.1, -0.1, 0.1], (0.0, 0.0))
    rng = np.random.default_rng(0)
    last = None
    for i in range(33, 790, 33):
        c_P = tr.p[i] @ c_T_w[:3, :3].T + c_T_w[:3, 3]
        z = [cam.fx * c_P[0] / c_P[2] + cam.cx, cam.fy * c_P[1] / c_P[2] + cam.cy, cam.fx * 0.02 / c_P[2]]
        ekf.update(tr.t[i], np.asarray(z) + rng.normal(0, [0.3, 0.3, 0.2]))
        last = i
    err = ekf.x[:3] - tr.p[last]
    # pixel noise 0.3 px at ~1 m is ~0.5 mm laterally; depth from a 0.2 px radius noise is
    # ~2 cm per frame at r ~ 12 px, averaged by the filter over ~23 frames
    assert np.linalg.norm(err[:2]) < 0.005
    assert abs(err[2]) < 0.02
    assert np.linalg.norm(ekf.x[3:6] - tr.v[last]) < 0.15


def test_throw_model_solves_and_jacobian_matches_finite_difference():
    m = ThrowModel(0.3, K)
    tgt = ThrowTarget(math.radians(-12), math.pi + math.radians(6), 0.86)
    u, J = m.solve(tgt, [math.radians(10), 14.6, math.radians(6)])
    np.testing.assert_allclose(m.error(u, tgt), 0.0, atol=1e-5)
    du = np.array([2e-4, 0.0, 0.0])
    fd = (m.error(u + du, tgt) - m.error(u - du, tgt)) / 4e-4
    np.testing.assert_allclose(J[:, 0], fd, rtol=0.05, atol=1e-3)
    # release speed: L ω along the tangent
    p, v = release_state(u, 0.3)
    assert np.linalg.norm(v) == pytest.approx(0.3 * u[1]) and np.linalg.norm(p) == pytest.approx(0.3)


def test_run_to_run_cancels_a_constant_bias():
    # a linear plant e = J (u - u*) : u_{j+1} = u_j - γ J^-1 e_j contracts by (1 - γ) per throw
    J = np.array([[3.0, 0.07, 0.0], [0.0, 0.0, 0.3], [-0.07, 0.05, 0.0]])
    r = RunToRun(gamma=0.5, max_step=(1, 1, 1))
    bias = np.array([0.01, -0.3, 0.02])
    for _ in range(8):
        e = J @ (r.offset["A"] - bias)
        r.update("A", J, e)
    np.testing.assert_allclose(r.offset["A"], bias, atol=1e-3 * np.abs(bias).max() * 10)


def test_run_to_run_first_gains_average_the_misses():
    # γ_j = max(γ, 1/(j + 1)) on e_j = J (u_j − u*) + n_j: by hand, the offset error after
    # n updates is −J⁻¹ × (mean of n_0 … n_{n−1}) while 1/n ≥ γ: the first step cancels the
    # bias whole, the next ones average the noise; with gamma_first = gamma the gain is
    # constant, as before
    J = np.array([[3.0, 0.07, 0.0], [0.0, 0.0, 0.3], [-0.07, 0.05, 0.0]])
    bias = np.array([0.01, -0.3, 0.02])
    noise = np.random.default_rng(1).normal(scale=0.005, size=(10, 3))
    r = RunToRun(gamma=0.1, max_step=(1, 1, 1), gamma_first=1.0)
    for j, n in enumerate(noise):
        r.update("A", J, J @ (r.offset_for("A") - bias) + n)
        expect = bias - np.linalg.solve(J, noise[: j + 1].mean(axis=0))
        np.testing.assert_allclose(r.offset["A"], expect, atol=1e-12)
    const = RunToRun(gamma=0.1, max_step=(1, 1, 1))
    const.update("A", J, J @ -bias)
    np.testing.assert_allclose(const.offset["A"], 0.1 * bias, atol=1e-12)
    with pytest.raises(ValueError, match="gamma_first"):
        RunToRun(gamma=0.1, gamma_first=1.5)


def test_arm_and_virtual_angles_are_inverse():
    for cup in ("A", "B"):
        pan, tilt = arm_angles(cup, 3.0, -0.2)
        phi, th = virtual_angles(cup, pan, tilt)
        assert math.isclose(math.cos(phi), math.cos(3.0), abs_tol=1e-12) and th == pytest.approx(-0.2)


def test_wind_models():
    assert np.allclose(Wind(WindConfig("none")).at(1.0), 0)
    w = Wind(WindConfig("steady", speed=0.6, direction=0.0))
    assert np.allclose(w.at(3.0), [0.6, 0, 0])
    g = Wind(WindConfig("gusty", speed=0.5, gust_sigma=0.25, gust_tau=0.5), seed=1)
    samples = np.array([g.at(t) for t in np.arange(0, 200, 0.01)])
    # the OU gust has the configured stationary standard deviation (±15 % over 400 τ)
    assert samples[:, 0].std() == pytest.approx(0.25, rel=0.15)
    assert np.linalg.norm(samples.mean(0)[:2]) == pytest.approx(0.5, abs=0.1)
    with pytest.raises(ValueError, match="wind"):
        WindConfig("storm")


def test_restitution_calibration_hits_target():
    s, e = calibrate_restitution(0.4)
    assert e == pytest.approx(0.4, abs=0.01)
    assert measure_restitution(s) == pytest.approx(e)


def test_cups_hold_a_dropped_ball():
    for cup_x, cant in ((0.3, 0.14), (-0.3, 0.14)):
        w = JugglerWorld(ArmConfig(), BallConfig(), 1, restitution=0.1, cant=cant)
        try:
            w.set_arm(0.0, 0.0, 0.0, 0.0)
            w.place_ball(0, (cup_x + 0.01, 0.0, 0.1), (0.0, 0.0, -3.0))
            for _ in range(500):
                w.set_arm(0.0, 0.0, 0.0, 0.0)
                (p, v), = w.step((0.0, 0.0, 0.0))
            assert abs(p[0] - cup_x) < 0.005 and abs(p[2]) < 0.005 and np.linalg.norm(v) < 0.05
        finally:
            w.close()


def test_throw_model_jacobian_is_taken_at_the_solution():
    # from the report's ~1 s throw as the start guess to the pattern's 0.55 s flight: the
    # launch moves far, and the Ĵ returned must be the finite difference at the solution
    m = ThrowModel(0.3, K)
    tgt = ThrowTarget(math.radians(-12), math.pi - math.radians(9), 0.55, phi_release=math.radians(9))
    u, J = m.solve(tgt, [math.radians(10), 14.6, 0.0], iters=20)
    np.testing.assert_allclose(m.error(u, tgt), 0.0, atol=1e-5)
    for i, h in enumerate((1e-4, 1e-3, 1e-4)):
        du = np.zeros(3)
        du[i] = h
        fd = (m.error(u + du, tgt) - m.error(u - du, tgt)) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-6, atol=1e-9)

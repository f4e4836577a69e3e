import numpy as np
import pinocchio as pin
import pytest

from eyehand.robot.controllers import (
    CONTROLLERS,
    ComputedTorque,
    DisturbanceObserver,
    PDSlidingMode,
    make_controller,
)
from eyehand.robot.dynamics import ArmDynamics
from eyehand.robot.plants import PinocchioPlant
from eyehand.robot.tracking import run_tracking


def _energy(plant):
    m, d = plant.model, plant.data
    return pin.computeKineticEnergy(m, d, plant.q, plant.v) + pin.computePotentialEnergy(m, d, plant.q)


def test_frictionless_unforced_plant_conserves_energy():
    plant = PinocchioPlant(torque_limit=np.full(5, 1e9))
    plant.reset([0.3, 1.0, -0.5, 0.8, 0.0], [0.5, 0.0, 0.3, -0.2, 1.0])
    e0 = _energy(plant)
    for _ in range(1000):
        plant.step(np.zeros(5), 1e-3)
    # RK4 at 1 ms on a ~10 rad/s system: relative drift ~ (w dt)^4 per step, well below 1e-6
    assert abs(_energy(plant) - e0) < 1e-6 * abs(e0)


def test_plant_held_by_gravity_and_force_compensation_stays_put():
    force = np.array([0.3, 0.0, -2.0])
    plant = PinocchioPlant(payload=0.1, tool_force=lambda t: force, coulomb=0.0)
    q = np.array([0.2, 0.6, 0.7, 0.3, 0.0])
    plant.reset(q)
    hold = pin.computeGeneralizedGravity(plant.model, plant.data, q) - plant.external_torque(0.0, q)
    for _ in range(500):
        plant.step(hold, 1e-3)
    np.testing.assert_allclose(plant.q, q, atol=1e-12)


def test_plant_clips_torque():
    plant = PinocchioPlant()
    plant.reset(np.zeros(5))
    free = PinocchioPlant(torque_limit=np.full(5, 1e9))
    free.reset(np.zeros(5))
    plant.step(np.full(5, 10.0), 1e-3)
    free.step(np.full(5, 3.0), 1e-3)
    np.testing.assert_allclose(plant.v, free.v, atol=1e-15)


def test_ctc_on_an_exact_model_tracks_to_discretisation_error():
    dyn = ArmDynamics()
    plant = PinocchioPlant()  # same model as the controller's nominal one, no disturbance
    ctrl = ComputedTorque(dyn)
    q_d = np.array([0.1, 0.4, 0.6, 0.2, 0.0])
    plant.reset(q_d + 0.01)
    for k in range(3000):
        tau = ctrl(k * 1e-3, plant.q, plant.v, q_d, np.zeros(5), np.zeros(5))
        plant.step(tau, 1e-3)
    # critically damped at 10 rad/s: e(3 s) ~ 0.01 (1 + 30) e^-30 ~ 3e-14
    np.testing.assert_allclose(plant.q, q_d, atol=1e-9)


def test_observer_estimates_a_constant_tool_force():
    force = np.array([0.0, 0.0, -2.0])
    plant = PinocchioPlant(tool_force=lambda t: force)
    dob = DisturbanceObserver(ComputedTorque(ArmDynamics()), cutoff=100.0)
    q_d = np.array([0.0, 0.5, 0.8, 0.4, 0.0])
    plant.reset(q_d)
    for k in range(2000):
        tau = dob(k * 1e-3, plant.q, plant.v, q_d, np.zeros(5), np.zeros(5))
        plant.step(tau, 1e-3)
    # M q'' + h = tau + d with d = J^T F: the estimate converges to it
    np.testing.assert_allclose(dob.d_hat, plant.external_torque(0.0, plant.q), atol=1e-6)
    np.testing.assert_allclose(plant.q, q_d, atol=1e-6)


def test_sliding_mode_switching_variants():
    sign = PDSlidingMode(gain=0.5, boundary=0.0)
    layer = PDSlidingMode(gain=0.5, boundary=0.1)
    s = np.array([-1.0, -0.05, 0.0, 0.05, 1.0])
    np.testing.assert_allclose(sign.switching(s), [-1, -1, 0, 1, 1])
    np.testing.assert_allclose(layer.switching(s), [-1, -0.5, 0, 0.5, 1])
    with pytest.raises(ValueError, match="boundary"):
        PDSlidingMode(boundary=-1)
    with pytest.raises(ValueError, match="controller must be one of"):
        make_controller("lqr")


@pytest.fixture(scope="module")
def tracking_table():
    return {c: run_tracking(c).result for c in CONTROLLERS}


def test_benchmark_observers_beat_their_base_controllers(tracking_table):
    assert tracking_table["ctc+dob"].rms_deg < 0.1 * tracking_table["ctc"].rms_deg
    assert tracking_table["smc+dob"].rms_deg < 0.1 * tracking_table["smc"].rms_deg
    # feed-forward of the reference acceleration helps: CTC beats PD + gravity
    assert tracking_table["ctc"].rms_deg < tracking_table["pd"].rms_deg


def test_benchmark_best_controller_meets_the_target(tracking_table):
    best = min(tracking_table.values(), key=lambda r: r.rms_deg)
    assert best.rms_deg <= 0.01
    assert best.tool_rms_mm <= 0.3
    for r in tracking_table.values():
        assert r.torque_limit_respected
        assert len(r.rms_deg_per_joint) == 5


def test_encoder_quantisation_limits_tracking_to_about_a_tick():
    from eyehand.robot.tracking import BenchmarkSpec

    spec = BenchmarkSpec(encoder_ticks=4096, duration=3.0, window=(1.0, 3.0))
    r = run_tracking("ctc+dob", spec=spec, cutoff=50.0).result
    tick_deg = 360 / 4096
    # the controller cannot see below one tick, so it cannot do much better than that, and
    # the observer still removes most of the payload error (CTC alone: several degrees)
    assert 0.1 * tick_deg < r.rms_deg < 3 * tick_deg


def test_extended_state_observer_gains_place_the_poles():
    # The error of the current estimator evolves as e⁺ = A (I − L C) e: all three of its
    # eigenvalues must sit at exp(−bandwidth dt), the closed-form pole placement.
    from eyehand.robot.controllers import ExtendedStateObserver

    dt, bandwidth = 1e-3, 60.0
    L = ExtendedStateObserver._gains(bandwidth, dt)
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    closed = A @ (np.eye(3) - np.outer(L, C))
    # the characteristic polynomial is (z − p)³: compare coefficients, which are well
    # conditioned (a triple root itself is not: eigenvalues scatter by eps^(1/3))
    p = np.exp(-bandwidth * dt)
    np.testing.assert_allclose(np.poly(closed), [1.0, -3 * p, 3 * p * p, -p**3], atol=1e-12)


def test_real_sensing_delays_and_quantises_what_the_controller_sees():
    from eyehand.robot.tracking import BenchmarkSpec, _Encoder

    spec = BenchmarkSpec(encoder_ticks=4096, delay_steps=1)
    tick = 2 * np.pi / 4096
    sensor = _Encoder(spec, np.zeros(5))
    first, _ = sensor(np.full(5, 10.4 * tick))
    second, _ = sensor(np.full(5, 20.6 * tick))
    # one period late, and rounded to the nearest tick
    np.testing.assert_array_equal(first, np.zeros(5))
    np.testing.assert_allclose(second, np.full(5, 10 * tick), rtol=0, atol=1e-15)


@pytest.mark.slow
def test_real_sensing_best_controller_meets_the_target():
    # Issue 17: 4096-tick positions, 1 ms old, 1 kHz. Without estimation the observer of
    # the ideal-sensing benchmark loses an order of magnitude (≈ 0.12°); the extended
    # state observer with delay compensation must hold 0.05° and 0.5 mm (one tick is
    # 0.088°: the target is half a tick RMS).
    r = run_tracking("smc+eso", sensing="real").result
    assert r.extra["encoder_ticks"] == 4096 and r.extra["delay_steps"] == 1
    assert r.rms_deg <= 0.05 and r.tool_rms_mm <= 0.5
    assert r.torque_limit_respected

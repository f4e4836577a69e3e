import math

import pytest

from eyehand.juggle.config import JugglerConfig, default_pan, default_tilt
from eyehand.juggle.plant import Actuator, AxisPlant, current_from_code, dac_saturate


def test_dac_saturates_and_pan_slope_is_negative():
    cfg = default_tilt()
    assert dac_saturate(-5, cfg) == 0 and dac_saturate(1e9, cfg) == 65535
    pan = default_pan()
    assert current_from_code(60000, pan) < 0 < current_from_code(60000, cfg)
    # 0 V at the mid code leaves only the offset
    assert current_from_code(cfg.code_zero, cfg) == pytest.approx(cfg.amp_offset)


def test_constant_torque_reaches_viscous_steady_state():
    cfg = default_tilt()
    p = AxisPlant(cfg)
    tau = 0.05
    for _ in range(8000):  # 8 s = 6.8 mechanical time constants J/F_v
        p.step_torque(tau)
    # steady state: F_v w = tau - F_c
    assert p.omega == pytest.approx((tau - cfg.F_c) / cfg.F_v, rel=2e-3)


def test_speed_saturation_and_stiction():
    cfg = default_tilt()
    p = AxisPlant(cfg)
    for _ in range(3000):
        p.step_torque(1.0)
    assert p.omega == pytest.approx(cfg.max_speed)  # 754 rad/s / 40 = 18.85 rad/s
    assert cfg.max_speed == pytest.approx(18.85, abs=0.01)
    q = AxisPlant(cfg)
    for _ in range(500):
        q.step_torque(0.9 * cfg.F_s)  # below breakaway: never moves
    assert q.omega == 0.0 and q.theta == 0.0


def test_initial_acceleration_is_tau_over_J():
    cfg = default_pan()
    p = AxisPlant(cfg, substeps=8)
    tau = 0.5
    p.step_torque(tau)
    # over 1 ms the viscous term changes the acceleration by F_v w / tau ~ 1e-3 relative
    assert p.omega / 1e-3 == pytest.approx((tau - cfg.F_c) / cfg.J_eff, rel=2e-3)


def test_encoder_register_wraps():
    cfg = default_tilt()
    p = AxisPlant(cfg, encoder_offset=4090)
    assert p.register == 4090
    p.theta = 10 * 2 * math.pi / 4096 + 1e-9
    assert p.register == (4090 + 10) % 4096 == 4


def test_actuator_inverts_the_true_line():
    cfg = default_pan()
    slope = cfg.amp_gain * cfg.volts_per_code
    act = Actuator(cfg, slope, cfg.amp_offset - slope * cfg.code_zero)
    p = AxisPlant(cfg)
    p.step(act.code_for_torque(0.3))
    assert p.torque == pytest.approx(0.3, abs=cfg.torque_per_amp * abs(slope))  # one code
    assert JugglerConfig().axis("pan") == cfg

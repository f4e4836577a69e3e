"""The nonlinear pan-tilt plant: DAC code in, encoder register out.

Signal chain per axis, as the report's figure 7 ("end to end model of a single joint"):
DAC code → saturation to the code range → volts → amplifier current (per-channel gain and
offset) → torque n K_t I → joint physics τ = J_eff θ'' + F_v θ' + F_c sign(θ') with stiction
and the motor speed saturation → shaft angle → a 4096-count encoder whose register wraps.

Scalar Python on purpose: the juggling simulation steps this 1000 times a second for ten
simulated minutes, and numpy's per-call overhead would dominate two-element arrays.
"""

from __future__ import annotations

import math

from eyehand.juggle.config import AxisConfig, JugglerConfig


def dac_saturate(code: float, cfg: AxisConfig) -> int:
    """Round a requested DAC code and clip it to the converter's range."""
    c = int(round(code))
    return 0 if c < 0 else (cfg.code_max if c > cfg.code_max else c)


def current_from_code(code: int, cfg: AxisConfig) -> float:
    """Amplifier output current in A for a (saturated) DAC code."""
    volts = (code - cfg.code_zero) * cfg.volts_per_code
    return cfg.amp_gain * volts + cfg.amp_offset


class AxisPlant:
    """One joint, integrated with ``substeps`` semi-implicit Euler steps per call.

    Parameters
    ----------
    cfg : AxisConfig
    dt : float
        Duration of one :meth:`step` (the controller's zero-order hold), s.
    substeps : int
        Internal integration steps per ``dt``.
    theta0 : float
        Initial angle, rad.
    encoder_offset : int
        Register value at θ = 0, so tests can put the register wrap anywhere.
    """

    def __init__(self, cfg: AxisConfig, dt: float = 1e-3, substeps: int = 4,
                 theta0: float = 0.0, encoder_offset: int = 0):
        if dt <= 0 or substeps < 1:
            raise ValueError(f"need dt > 0 and substeps >= 1, got dt={dt}, substeps={substeps}")
        self.cfg = cfg
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.theta = float(theta0)
        self.omega = 0.0
        self.encoder_offset = int(encoder_offset)
        self.torque = 0.0
        self.current = 0.0
        self.time = 0.0

    def step(self, code: float) -> None:
        """Hold DAC ``code`` for one period ``dt``."""
        cfg = self.cfg
        self.current = current_from_code(dac_saturate(code, cfg), cfg)
        self.step_torque(self.current * cfg.torque_per_amp)

    def step_torque(self, tau: float) -> None:
        """Hold motor torque ``tau`` (N·m, output side) for one period ``dt``."""
        cfg = self.cfg
        self.torque = tau
        h = self.dt / self.substeps
        J, Fv, Fc, Fs, wmax = cfg.J_eff, cfg.F_v, cfg.F_c, cfg.F_s, cfg.max_speed
        w, th = self.omega, self.theta
        for _ in range(self.substeps):
            if w == 0.0:
                if abs(tau) <= Fs:  # stuck: static friction holds whatever it must
                    continue
                w_new = w + (tau - math.copysign(Fc, tau)) / J * h
            else:
                w_new = w + (tau - Fv * w - math.copysign(Fc, w)) / J * h
                if w_new * w < 0.0 and abs(tau) <= Fs:
                    w_new = 0.0  # friction stops the shaft within this step and holds it
            if w_new > wmax:
                w_new = wmax
            elif w_new < -wmax:
                w_new = -wmax
            th += 0.5 * (w + w_new) * h
            w = w_new
        self.omega, self.theta = w, th
        self.time += self.dt

    @property
    def counts(self) -> int:
        """Unwrapped encoder count (what an infinitely wide register would hold)."""
        return math.floor(self.theta * self.cfg.encoder_counts / (2.0 * math.pi)) + self.encoder_offset

    @property
    def register(self) -> int:
        """The encoder's position register, which wraps modulo ``encoder_counts``."""
        return self.counts % self.cfg.encoder_counts


class PanTiltPlant:
    """Both axes, decoupled (gravity balanced on tilt, as the report models them)."""

    def __init__(self, cfg: JugglerConfig | None = None, substeps: int = 4):
        self.cfg = cfg or JugglerConfig()
        self.tilt = AxisPlant(self.cfg.tilt, self.cfg.control_period, substeps)
        self.pan = AxisPlant(self.cfg.pan, self.cfg.control_period, substeps)

    def step(self, tilt_code: float, pan_code: float) -> None:
        self.tilt.step(tilt_code)
        self.pan.step(pan_code)


def counts_to_angle(delta_counts: float, cfg: AxisConfig) -> float:
    """Encoder counts to radians."""
    return delta_counts * 2.0 * math.pi / cfg.encoder_counts


class Actuator:
    """The controller's side of the DAC: torque wanted → DAC code, through a calibration.

    Parameters
    ----------
    cfg : AxisConfig
        Only the DAC layout and n K_t are used.
    slope, intercept : float
        Identified line I = slope * code + intercept (A per code, A). Defaults to the
        nominal, uncalibrated line (0.1 A/V, no offset, positive slope).
    """

    def __init__(self, cfg: AxisConfig, slope: float | None = None, intercept: float | None = None):
        self.cfg = cfg
        if slope is None:
            slope = 0.1 * cfg.volts_per_code
            intercept = -slope * cfg.code_zero
        self.slope = float(slope)
        self.intercept = float(intercept if intercept is not None else 0.0)

    def code_for_torque(self, tau: float) -> float:
        current = tau / self.cfg.torque_per_amp
        return (current - self.intercept) / self.slope

    def torque_limit(self) -> float:
        """The largest torque magnitude reachable in both directions under this calibration."""
        cfg = self.cfg
        t0 = (self.slope * 0 + self.intercept) * cfg.torque_per_amp
        t1 = (self.slope * cfg.code_max + self.intercept) * cfg.torque_per_amp
        return min(abs(t0), abs(t1))

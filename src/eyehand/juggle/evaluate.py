"""Every controller on the *nonlinear* plant: step metrics, 2 Hz tracking, 60 Hz sensor
noise, and the report's spec table (pass/fail per spec per controller per axis).

The loop is the real one: torque command → identified calibration → DAC code (quantised,
saturated) → plant → encoder register (wrapping, quantised) → unwrapped angle and
alpha-beta velocity → controller.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from eyehand.juggle.config import AxisConfig
from eyehand.juggle.plant import Actuator, AxisPlant
from eyehand.juggle.velocity import AlphaBetaVelocity


@dataclass(frozen=True)
class Specs:
    """The report's specifications (both axes), plus our reading of 'tracks a 2 Hz sinusoid'.

    ``step`` is the step size per axis used for the step metrics (rad); the pan step is the
    report's 0.1 rad, the tilt step about a quarter of the report's ±30° travel.
    """

    overshoot_pct: float = 5.0
    settling_time: float = 0.1
    ss_error: float = math.radians(1.0)
    sine_hz: float = 2.0
    sine_error_frac: float = 0.10
    noise_hz: float = 60.0
    noise_amplitude: float = 0.005
    step: dict = field(default_factory=lambda: {"tilt": 0.25, "pan": 0.1})
    sine_amplitude: dict = field(default_factory=lambda: {"tilt": 0.25, "pan": 0.1})

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class StepMetrics:
    overshoot_pct: float
    rise_time: float
    settling_time: float
    ss_error: float

    def to_dict(self) -> dict:
        return asdict(self)


def run_closed_loop(cfg: AxisConfig, controller, reference, *, actuator: Actuator,
                    dt: float = 1e-3, noise=None, encoder_offset: int = 1000, theta0: float = 0.0,
                    bandwidth: float = 1000.0):
    """Run ``controller`` against the nonlinear plant for ``len(reference)`` periods.

    Parameters
    ----------
    reference : (N,) array
        Reference angle per period, rad.
    noise : callable t -> float, optional
        Added to the true angle before the encoder quantises it (the sensor path).

    Returns
    -------
    t, theta, torque : (N,) ndarrays
        Time, true angle, commanded torque.
    """
    plant = AxisPlant(cfg, dt, theta0=theta0, encoder_offset=encoder_offset)
    est = AlphaBetaVelocity(dt, cfg.encoder_counts, bandwidth)
    counts = cfg.encoder_counts
    scale = counts / (2.0 * math.pi)
    base = plant.register * 2.0 * math.pi / counts - theta0
    est.reset(plant.register, theta0 + base)
    controller.reset(theta0)
    n = len(reference)
    t = dt * np.arange(n)
    theta = np.empty(n)
    torque = np.empty(n)
    for k in range(n):
        y = plant.theta + (noise(t[k]) if noise else 0.0)
        reg = (math.floor(y * scale) + encoder_offset) % counts
        th_m, w_m = est.update(reg)
        u = controller.update(reference[k], th_m - base, w_m)
        plant.step(actuator.code_for_torque(u))
        theta[k] = plant.theta
        torque[k] = u
    return t, theta, torque


def step_metrics(t, y, r: float, tail: float = 0.1) -> StepMetrics:
    """Overshoot (%), 10–90 % rise time, 2 % settling time, steady-state error (mean of the
    last ``tail`` seconds) of a step of size ``r`` from 0."""
    y = np.asarray(y) / r
    over = max(0.0, float(y.max() - 1.0)) * 100.0
    i10 = np.argmax(y >= 0.1)
    i90 = np.argmax(y >= 0.9)
    rise = float(t[i90] - t[i10]) if y.max() >= 0.9 else math.inf
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    settle = 0.0 if len(outside) == 0 else (float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else math.inf)
    n_tail = max(1, int(round(tail / (t[1] - t[0]))))
    return StepMetrics(over, rise, settle, float((y[-n_tail:].mean() - 1.0) * r))


@dataclass(frozen=True)
class ControllerEvaluation:
    """One controller on one axis: metrics, and pass/fail per spec."""

    controller: str
    axis: str
    step: StepMetrics
    sine_peak_error: float
    noisy_step: StepMetrics
    noise_ripple: float
    passes: dict

    @property
    def all_pass(self) -> bool:
        return all(self.passes.values())

    def to_dict(self) -> dict:
        return {"controller": self.controller, "axis": self.axis, "step": self.step.to_dict(),
                "sine_peak_error": self.sine_peak_error, "noisy_step": self.noisy_step.to_dict(),
                "noise_ripple": self.noise_ripple,
                "passes": dict(self.passes), "all_pass": self.all_pass}


def evaluate_controller(name: str, make_controller, cfg: AxisConfig, actuator: Actuator,
                        specs: Specs | None = None, dt: float = 1e-3) -> ControllerEvaluation:
    """Step, 2 Hz sine and 60 Hz-noise runs of a fresh controller from ``make_controller()``."""
    specs = specs or Specs()
    r = specs.step[cfg.name]
    n = int(round(0.6 / dt))
    ref = np.full(n, r)
    t, y, _ = run_closed_loop(cfg, make_controller(), ref, actuator=actuator, dt=dt)
    m = step_metrics(t, y, r)
    A = specs.sine_amplitude[cfg.name]
    ns = int(round(2.0 / dt))
    ts = dt * np.arange(ns)
    ref_s = A * np.sin(2 * np.pi * specs.sine_hz * ts)
    _, ys, _ = run_closed_loop(cfg, make_controller(), ref_s, actuator=actuator, dt=dt)
    last = ts >= 1.0
    sine_err = float(np.abs(ys[last] - ref_s[last]).max())
    noise = lambda tt: specs.noise_amplitude * math.sin(2 * math.pi * specs.noise_hz * tt)
    t, yn, _ = run_closed_loop(cfg, make_controller(), ref, actuator=actuator, dt=dt, noise=noise)
    mn = step_metrics(t, yn, r)
    # robustness reading of the report: with noise in the sensor path the true angle must
    # still hold the ±1° accuracy spec once the step has had twice the settling spec to settle
    ripple = float(np.abs(yn[t >= 2 * specs.settling_time] - r).max())
    passes = {
        "overshoot": m.overshoot_pct < specs.overshoot_pct,
        "settling": m.settling_time < specs.settling_time,
        "ss_error": abs(m.ss_error) < specs.ss_error,
        "sine_2hz": sine_err < specs.sine_error_frac * A,
        "noise_60hz": ripple < specs.ss_error,
    }
    return ControllerEvaluation(name, cfg.name, m, sine_err, mn, ripple, passes)

"""Tracking experiments: a controller drives a plant along a reference; errors are measured.

Scenarios
---------
``benchmark``
    The set-up of issue 4, item 3: Pinocchio plant at 1 kHz, armature 0.028 kg·m² per joint
    (known to the controller); unknown to it: 0.15 kg at the tool, viscous 0.05 N·m·s/rad
    and Coulomb 0.052 N·m per joint, and a tool force of a 2 N downward step at t = 2 s
    plus a 0.5 N, 1 Hz sinusoid along x; torques clipped to ±3 N·m; reference
    ``q0 + A sin(2π f t)`` per joint with f in 0.25–0.5 Hz; Kp = 100, Kd = 20; errors are
    RMS over all joints for t in [1, 6] s.
``wall``
    The same plant and disturbances, the reference a quintic joint move (3 s) from grasping
    a wall tile to above the tray, then a hold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eyehand.robot import ik_analytic
from eyehand.robot import model as arm
from eyehand.robot.controllers import make_controller
from eyehand.robot.dynamics import ArmDynamics
from eyehand.robot.kinematics import ArmKinematics
from eyehand.robot.pinmodel import load_arm_model
from eyehand.robot.plants import PinocchioPlant
from eyehand.robot.trajectories import quintic

SCENARIOS = ("benchmark", "wall")
PLANTS = ("pinocchio", "pybullet")
#: ``ideal``: exact, instant joint states. ``real``: what the STS3215 gives a 1 kHz loop —
#: positions quantised to 4096 ticks per turn, 1 ms old (:data:`REAL_SENSING`).
SENSING = ("ideal", "real")
REAL_SENSING = {"encoder_ticks": arm.TICKS_PER_REV, "delay_steps": 1}


@dataclass(frozen=True)
class BenchmarkSpec:
    """Parameters of the ``benchmark`` scenario (all SI)."""

    q0: tuple = (0.0, 0.5, 0.8, 0.4, 0.0)
    amplitude: tuple = (0.4, 0.3, 0.3, 0.3, 0.4)
    frequency_hz: tuple = (0.25, 0.3, 0.35, 0.4, 0.5)
    duration: float = 6.0
    window: tuple = (1.0, 6.0)
    dt: float = 1e-3
    payload_kg: float = 0.15
    viscous: float = 0.05
    coulomb: float = 0.052
    step_force_n: float = 2.0
    step_time: float = 2.0
    sine_force_n: float = 0.5
    sine_force_hz: float = 1.0
    #: Encoder resolution the controller sees (ticks/rev), None for exact measurements; with
    #: it, velocity is the first-order filtered difference of the quantised positions.
    encoder_ticks: int | None = None
    velocity_filter: float = 200.0
    #: Measurement delay in control periods: the controller sees the state this many periods old.
    delay_steps: int = 0

    def reference(self, t: np.ndarray):
        """``(q_d, q̇_d, q̈_d)`` each ``(len(t), 5)``."""
        t = np.atleast_1d(t)[:, None]
        w = 2 * np.pi * np.asarray(self.frequency_hz)
        amp, q0 = np.asarray(self.amplitude), np.asarray(self.q0)
        return (q0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t))

    def tool_force(self, t: float) -> np.ndarray:
        fx = self.sine_force_n * np.sin(2 * np.pi * self.sine_force_hz * t)
        fz = -self.step_force_n if t >= self.step_time else 0.0
        return np.array([fx, 0.0, fz])


def wall_reference(spec: BenchmarkSpec, t: np.ndarray, move_time: float = 3.0):
    """Quintic joint move from a wall-tile grasp (tool horizontal, facing +x) to the tray
    (tool pointing down), starting at t = 0.5 s."""
    grasp = ik_analytic.solve([0.36, 0.0, 0.20], 0.0, 0.0).closest_to(np.zeros(5))
    tray = ik_analytic.solve([0.16, -0.10, 0.05], np.pi / 2, 0.0).closest_to(grasp)
    q, v, a = quintic(grasp, tray, move_time, np.atleast_1d(t) - 0.5)
    return q, v, a


@dataclass(frozen=True)
class TrackingResult:
    """Errors of one run (degrees and mm, over the scoring window)."""

    controller: str
    plant: str
    scenario: str
    payload_kg: float
    rms_deg_per_joint: tuple
    max_deg_per_joint: tuple
    rms_deg: float
    max_deg: float
    tool_rms_mm: float
    tool_max_mm: float
    peak_torque_nm: tuple
    torque_limit_respected: bool
    window_s: tuple
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"controller": self.controller, "plant": self.plant, "scenario": self.scenario,
                "payload_kg": self.payload_kg,
                "rms_deg_per_joint": list(self.rms_deg_per_joint),
                "max_deg_per_joint": list(self.max_deg_per_joint),
                "rms_deg": self.rms_deg, "max_deg": self.max_deg,
                "tool_rms_mm": self.tool_rms_mm, "tool_max_mm": self.tool_max_mm,
                "peak_torque_Nm": list(self.peak_torque_nm),
                "torque_limit_respected": self.torque_limit_respected,
                "window_s": list(self.window_s), **self.extra}


@dataclass(frozen=True)
class TrackingRun:
    """Time series of a run: ``t (N,)``, ``q, q_desired, tau (N, 5)``."""

    t: np.ndarray
    q: np.ndarray
    q_desired: np.ndarray
    tau: np.ndarray
    result: TrackingResult


def make_plant(name: str, spec: BenchmarkSpec, gui: bool = False):
    if name == "pinocchio":
        return PinocchioPlant(armature=arm.ARMATURE, payload=spec.payload_kg,
                              viscous=spec.viscous, coulomb=spec.coulomb,
                              tool_force=spec.tool_force)
    if name == "pybullet":
        from eyehand.robot.backends.pybullet import PyBulletPlant

        return PyBulletPlant(payload=spec.payload_kg, viscous=spec.viscous,
                             coulomb=spec.coulomb, tool_force=spec.tool_force, dt=spec.dt,
                             gui=gui)
    raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {name!r}")


def run_tracking(controller: str, plant: str = "pinocchio", scenario: str = "benchmark",
                 payload_kg: float | None = None, spec: BenchmarkSpec | None = None,
                 gui: bool = False, sensing: str = "ideal", **controller_kwargs) -> TrackingRun:
    """Run one controller on one plant and scenario; see the module docstring.

    ``gui=True`` opens PyBullet's window for the ``pybullet`` plant (needs a display).
    ``sensing="real"`` sets :data:`REAL_SENSING` on the spec; the ``+eso`` controllers are
    built for it (they are told the delay).
    """
    spec = BenchmarkSpec() if spec is None else spec
    if sensing not in SENSING:
        raise ValueError(f"sensing must be one of {', '.join(SENSING)}, got {sensing!r}")
    if sensing == "real":
        spec = BenchmarkSpec(**{**spec.__dict__, **REAL_SENSING})
    if controller.endswith("+eso"):
        controller_kwargs.setdefault("delay", spec.delay_steps)
    if payload_kg is not None:
        if payload_kg < 0:
            raise ValueError(f"payload_kg must be >= 0, got {payload_kg}")
        spec = BenchmarkSpec(**{**spec.__dict__, "payload_kg": float(payload_kg)})
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {scenario!r}")
    t = np.arange(0.0, spec.duration + spec.dt / 2, spec.dt)
    reference = spec.reference if scenario == "benchmark" else (lambda tt: wall_reference(spec, tt))
    q_d, v_d, a_d = reference(t)
    sim = make_plant(plant, spec, gui=gui)
    # The controller knows the arm as the plant builds it: both plants carry the armature.
    ctrl = make_controller(controller, ArmDynamics(load_arm_model(armature=arm.ARMATURE)),
                           dt=spec.dt, **controller_kwargs)
    sim.reset(q_d[0], np.zeros(5))
    q_log, tau_log = np.zeros_like(q_d), np.zeros_like(q_d)
    q, v = sim.q.copy(), sim.v.copy()
    sensor = _Encoder(spec, q) if spec.encoder_ticks or spec.delay_steps else None
    for k, tk in enumerate(t):
        q_meas, v_meas = sensor(q) if sensor else (q, v)
        tau = ctrl(tk, q_meas, v_meas, q_d[k], v_d[k], a_d[k])
        q_log[k], tau_log[k] = q, tau
        q, v = sim.step(tau, spec.dt)
    if hasattr(sim, "close"):
        sim.close()
    return TrackingRun(t, q_log, q_d, tau_log,
                       _score(ctrl.name, plant, scenario, spec, t, q_log, q_d, tau_log))


class _Encoder:
    """Quantised (if ``encoder_ticks``), delayed (by ``delay_steps``) joint positions and a
    filtered finite-difference velocity of them."""

    def __init__(self, spec: BenchmarkSpec, q0: np.ndarray):
        self.res = 2 * np.pi / spec.encoder_ticks if spec.encoder_ticks else 0.0
        self.dt = spec.dt
        self.alpha = spec.velocity_filter * spec.dt / (1 + spec.velocity_filter * spec.dt)
        self.prev = self._quantise(q0)
        self.v = np.zeros_like(q0)
        self.queue = [self.prev] * spec.delay_steps

    def _quantise(self, q):
        return np.round(q / self.res) * self.res if self.res else np.array(q, float)

    def __call__(self, q: np.ndarray):
        self.queue.append(self._quantise(q))
        qm = self.queue.pop(0)
        self.v = self.v + self.alpha * ((qm - self.prev) / self.dt - self.v)
        self.prev = qm
        return qm, self.v.copy()


def _score(name, plant, scenario, spec, t, q, q_d, tau) -> TrackingResult:
    win = (t >= spec.window[0]) & (t <= spec.window[1])
    err = np.degrees(q_d[win] - q[win])
    kin = ArmKinematics()
    tool_err = np.array([np.linalg.norm(kin.pose(a)[:3, 3] - kin.pose(b)[:3, 3])
                         for a, b in zip(q[win][::10], q_d[win][::10])]) * 1e3
    peak = np.abs(tau).max(axis=0)
    return TrackingResult(
        name, plant, scenario, spec.payload_kg,
        tuple(float(x) for x in np.sqrt(np.mean(err**2, axis=0))),
        tuple(float(x) for x in np.abs(err).max(axis=0)),
        float(np.sqrt(np.mean(err**2))), float(np.abs(err).max()),
        float(np.sqrt(np.mean(tool_err**2))), float(tool_err.max()),
        tuple(float(x) for x in peak), bool(np.all(peak <= arm.TORQUE_LIMITS + 1e-12)),
        spec.window, {"tool_error_sample_period_s": 10 * spec.dt,
                      "encoder_ticks": spec.encoder_ticks, "delay_steps": spec.delay_steps})

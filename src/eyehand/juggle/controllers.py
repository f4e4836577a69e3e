"""Discrete joint controllers run at the 1 ms control period.

Each controller maps (reference, measured angle, estimated velocity) to a torque command
and knows the actuator's torque limit, so that its integrator does not wind up while the
DAC is saturated. Designs (gains) come from :mod:`eyehand.juggle.design`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class PIDGains:
    """Parallel-form PID, u = Kp e + Ki ∫e dt + Kd de/dt.

    ``b`` weights the reference in the proportional term (b = 1: plain PID; b < 1 softens
    the step kick); the derivative acts on the measurement only, through a first-order
    filter of time constant ``Tf`` (s). ``Tt`` is the anti-windup back-calculation time.
    """

    Kp: float
    Ki: float
    Kd: float
    Tf: float = 2e-3
    b: float = 1.0
    Tt: float = 0.01

    def to_dict(self) -> dict:
        return asdict(self)


def labview_from_parallel(Kp: float, Ki: float, Kd: float) -> tuple[float, float, float]:
    """Parallel (Kp, Ki, Kd) → LabVIEW PID (Kc, Ti, Td) with Ti, Td in *minutes*.

    The report's conversion: Ti = Kp / (60 Ki), Td = Kd / (60 Kp).
    """
    if Kp == 0:
        raise ValueError("Kp must be non-zero for the LabVIEW form")
    Ti = math.inf if Ki == 0 else Kp / (60.0 * Ki)
    return Kp, Ti, Kd / (60.0 * Kp)


def parallel_from_labview(Kc: float, Ti_min: float, Td_min: float) -> tuple[float, float, float]:
    """LabVIEW (Kc, Ti, Td in minutes) → parallel (Kp, Ki, Kd); Ti = inf disables I."""
    if Ti_min <= 0:
        raise ValueError(f"Ti must be positive minutes (inf for no integral), got {Ti_min}")
    Ki = 0.0 if math.isinf(Ti_min) else Kc / (60.0 * Ti_min)
    return Kc, Ki, Kc * 60.0 * Td_min


class PID:
    """Discrete PID (backward Euler) with back-calculation anti-windup."""

    def __init__(self, gains: PIDGains, dt: float, u_max: float):
        self.g, self.dt, self.u_max = gains, float(dt), float(u_max)
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        self.i = 0.0
        self.d = 0.0
        self.y_prev = y0

    def update(self, r: float, y: float, omega: float | None = None, r_dot: float | None = None) -> float:
        """Torque for reference ``r`` and measurement ``y``. With ``r_dot`` (trajectory
        tracking) the derivative acts on the velocity error, otherwise on −ẏ only."""
        g, dt = self.g, self.dt
        e = r - y
        a = g.Tf / (g.Tf + dt)
        self.d = a * self.d + g.Kd * (1.0 - a) * ((r_dot or 0.0) - (y - self.y_prev) / dt)
        self.y_prev = y
        v = g.Kp * (g.b * r - y) + self.i + self.d
        u = min(max(v, -self.u_max), self.u_max)
        self.i += g.Ki * dt * e + dt / g.Tt * (u - v)
        return u


@dataclass(frozen=True)
class StateFeedbackGains:
    """u = −K [∫(θ − r), θ − r, ω]; from a discrete LQR on the ZOH model."""

    K_int: float
    K_pos: float
    K_vel: float
    Tt: float = 0.01

    def to_dict(self) -> dict:
        return asdict(self)


class StateFeedback:
    """LQR state feedback with integral action and the same anti-windup as :class:`PID`."""

    def __init__(self, gains: StateFeedbackGains, dt: float, u_max: float):
        self.g, self.dt, self.u_max = gains, float(dt), float(u_max)
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        self.z = 0.0

    def update(self, r: float, y: float, omega: float | None = None) -> float:
        g = self.g
        e = y - r
        v = -(g.K_int * self.z + g.K_pos * e + g.K_vel * (omega or 0.0))
        u = min(max(v, -self.u_max), self.u_max)
        # back-calculation: when saturated, bleed the integral so that v tracks u
        self.z += self.dt * e - self.dt / g.Tt * (u - v) / g.K_int
        return u


@dataclass(frozen=True)
class LeadGains:
    """C(z) = K (z − a) / (z − p): the root-locus / pole-placement compensator."""

    K: float
    a: float
    p: float

    def to_dict(self) -> dict:
        return asdict(self)


class Lead:
    """The lead compensator as a difference equation u_k = p u_{k−1} + K (e_k − a e_{k−1})."""

    def __init__(self, gains: LeadGains, dt: float, u_max: float):
        self.g, self.dt, self.u_max = gains, float(dt), float(u_max)
        self.reset()

    def reset(self, y0: float = 0.0) -> None:
        self.u_prev = 0.0
        self.e_prev = None

    def update(self, r: float, y: float, omega: float | None = None) -> float:
        e = r - y
        if self.e_prev is None:
            self.e_prev = e
        v = self.g.p * self.u_prev + self.g.K * (e - self.g.a * self.e_prev)
        self.e_prev = e
        # the compensator's state is its own (saturated) output, like a DAC-limited loop
        self.u_prev = min(max(v, -self.u_max), self.u_max)
        return self.u_prev

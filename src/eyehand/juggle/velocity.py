"""Shaft velocity from a wrapping encoder register: the report's finite difference with
overflow handling, and a filtered (alpha-beta) estimator.

The report's LabVIEW velocity spiked whenever the position register overflowed; the fix was
to add or subtract one revolution whenever a 1 ms difference implied a speed beyond
±53 rad/s (the shaft cannot exceed 18.85 rad/s). At 1 ms and 4096 counts per revolution one
count is 1.534 rad/s, so the raw difference is coarse; the alpha-beta filter trades a little
lag for far less quantisation noise.
"""

from __future__ import annotations

import math

import numpy as np

REPORT_WRAP_LIMIT = 53.0  # rad/s, the report's out-of-range threshold


def _unwrap_delta(dtheta: float, dt: float, limit: float) -> float:
    if abs(dtheta) / dt > limit:
        dtheta -= 2.0 * math.pi * round(dtheta / (2.0 * math.pi))
    return dtheta


def finite_difference(registers, dt: float = 1e-3, counts: int = 4096,
                      limit: float = REPORT_WRAP_LIMIT) -> tuple[np.ndarray, np.ndarray]:
    """Unwrapped position and finite-difference velocity from a register sequence.

    Parameters
    ----------
    registers : (N,) int array
        Encoder register samples, each in ``[0, counts)``.
    dt : float
        Sample period, s.
    limit : float
        A difference implying more than this speed (rad/s) is taken as a wrap.

    Returns
    -------
    theta : (N,) ndarray
        Continuous angle in rad, starting at ``registers[0]``'s angle.
    omega : (N,) ndarray
        Velocity in rad/s; ``omega[0] = 0``.
    """
    reg = np.asarray(registers, dtype=np.int64)
    if reg.ndim != 1 or len(reg) < 1:
        raise ValueError(f"registers must be a non-empty 1-D array, got shape {reg.shape}")
    d = np.diff(reg) * (2.0 * np.pi / counts)
    wrap = np.abs(d) / dt > limit
    d[wrap] -= 2.0 * np.pi * np.round(d[wrap] / (2.0 * np.pi))
    theta = reg[0] * (2.0 * np.pi / counts) + np.concatenate([[0.0], np.cumsum(d)])
    omega = np.concatenate([[0.0], d / dt])
    return theta, omega


class FiniteDifferenceVelocity:
    """Streaming form of :func:`finite_difference`, one register sample per call."""

    def __init__(self, dt: float = 1e-3, counts: int = 4096, limit: float = REPORT_WRAP_LIMIT):
        self.dt, self.counts, self.limit = float(dt), int(counts), float(limit)
        self._prev: int | None = None
        self.theta = 0.0
        self.omega = 0.0

    def reset(self, register: int, theta: float | None = None) -> None:
        self._prev = int(register)
        self.theta = register * 2.0 * math.pi / self.counts if theta is None else float(theta)
        self.omega = 0.0

    def update(self, register: int) -> tuple[float, float]:
        if self._prev is None:
            self.reset(register)
            return self.theta, 0.0
        d = _unwrap_delta((int(register) - self._prev) * 2.0 * math.pi / self.counts, self.dt, self.limit)
        self._prev = int(register)
        self.theta += d
        self.omega = d / self.dt
        return self.theta, self.omega


class AlphaBetaVelocity:
    """Alpha-beta filter on the unwrapped encoder angle.

    The gains put both observer poles at ``λ = exp(-bandwidth · dt)`` (critically damped):
    α = 1 − λ², β = (1 − λ)².

    Parameters
    ----------
    bandwidth : float
        Observer bandwidth, rad/s.
    """

    def __init__(self, dt: float = 1e-3, counts: int = 4096, bandwidth: float = 250.0,
                 limit: float = REPORT_WRAP_LIMIT):
        if bandwidth <= 0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        lam = math.exp(-bandwidth * dt)
        self.alpha = 1.0 - lam * lam
        self.beta = (1.0 - lam) ** 2
        self._fd = FiniteDifferenceVelocity(dt, counts, limit)
        self.dt = float(dt)
        self.theta = 0.0
        self.omega = 0.0
        self._started = False

    def reset(self, register: int, theta: float | None = None) -> None:
        self._fd.reset(register, theta)
        self.theta, self.omega, self._started = self._fd.theta, 0.0, True

    def update(self, register: int) -> tuple[float, float]:
        if not self._started:
            self.reset(register)
            return self.theta, 0.0
        measured, _ = self._fd.update(register)
        pred = self.theta + self.omega * self.dt
        r = measured - pred
        self.theta = pred + self.alpha * r
        self.omega += self.beta / self.dt * r
        return self.theta, self.omega

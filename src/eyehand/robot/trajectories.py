"""Joint and Cartesian trajectories: cubic, quintic, trapezoidal, straight lines.

Every joint-space generator returns ``(q, q̇, q̈)`` arrays of shape ``(len(t), n)``;
times outside ``[0, T]`` hold the end points. Cartesian moves interpolate the position on a
straight line and the orientation along the geodesic (``R0 · exp(s · log(R0ᵀ R1))``) with
one time scaling ``s(t)`` for both, so the tool turns while it travels.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def _prep(q0, q1, duration, t):
    q0, q1 = np.atleast_1d(np.asarray(q0, float)), np.atleast_1d(np.asarray(q1, float))
    if q0.shape != q1.shape:
        raise ValueError(f"q0 and q1 must have the same shape, got {q0.shape} and {q1.shape}")
    if not duration > 0:
        raise ValueError(f"duration must be > 0 s, got {duration}")
    tau = np.clip(np.atleast_1d(np.asarray(t, float)) / duration, 0.0, 1.0)[:, None]
    return q0, q1 - q0, tau


def cubic(q0, q1, duration: float, t):
    """Cubic rest-to-rest: ``s = 3τ² − 2τ³`` (zero end velocities)."""
    q0, dq, tau = _prep(q0, q1, duration, t)
    s, sd, sdd = 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2, 6 - 12 * tau
    inside = (tau > 0) & (tau < 1)
    return q0 + s * dq, sd * dq / duration * inside, sdd * dq / duration**2 * inside


def quintic(q0, q1, duration: float, t):
    """Quintic rest-to-rest: ``s = 10τ³ − 15τ⁴ + 6τ⁵`` (zero end velocity and acceleration)."""
    q0, dq, tau = _prep(q0, q1, duration, t)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    sd = 30 * tau**2 - 60 * tau**3 + 30 * tau**4
    sdd = 60 * tau - 180 * tau**2 + 120 * tau**3
    return q0 + s * dq, sd * dq / duration, sdd * dq / duration**2


def trapezoidal_duration(distance: float, v_max: float, a_max: float) -> float:
    """Shortest time to cover ``distance`` from rest to rest under ``v_max`` and ``a_max``."""
    if not (v_max > 0 and a_max > 0):
        raise ValueError(f"v_max and a_max must be > 0, got {v_max}, {a_max}")
    distance = abs(distance)
    if distance * a_max <= v_max**2:  # triangular: never reaches v_max
        return 2 * np.sqrt(distance / a_max)
    return distance / v_max + v_max / a_max


def trapezoidal(q0, q1, v_max, a_max, t):
    """Trapezoidal velocity profile, all joints synchronised to the slowest one.

    Returns ``(q, q̇, q̈, duration)``. All joints share one normalised profile ``s(τ)``
    whose acceleration phase is the fraction ``ta`` of the duration; its peak rate is
    ``1/(1 − ta)``. The duration is the longest single-joint time, and ``ta`` the largest
    value that keeps every joint under its ``v_max`` (``ta ≤ 1 − |Δq|/(v_max T)``); that
    choice also maximises ``ta(1 − ta)``, so it keeps the accelerations
    ``|Δq| / (ta (1 − ta) T²)`` under ``a_max``.
    """
    q0, q1 = np.atleast_1d(np.asarray(q0, float)), np.atleast_1d(np.asarray(q1, float))
    v_max = np.broadcast_to(np.asarray(v_max, float), q0.shape)
    a_max = np.broadcast_to(np.asarray(a_max, float), q0.shape)
    dq = q1 - q0
    duration = max(trapezoidal_duration(d, v, a) for d, v, a in zip(dq, v_max, a_max))
    tau = np.clip(np.atleast_1d(np.asarray(t, float)) / max(duration, 1e-300), 0.0, 1.0)
    if duration == 0:
        zero = np.zeros((len(tau), len(q0)))
        return q0 + zero, zero, zero, 0.0
    ta = float(min(0.5, np.min(1 - np.abs(dq) / (v_max * duration))))
    vel, acc = 1 / (1 - ta), 1 / (ta * (1 - ta))
    s = np.where(tau < ta, 0.5 * acc * tau**2,
                 np.where(tau <= 1 - ta, 0.5 * acc * ta**2 + vel * (tau - ta),
                          1 - 0.5 * acc * (1 - tau) ** 2))
    inside = (tau > 0) & (tau < 1)
    sd = np.where(tau < ta, acc * tau, np.where(tau <= 1 - ta, vel, acc * (1 - tau))) * inside
    sdd = np.where(tau < ta, acc, np.where(tau <= 1 - ta, 0.0, -acc)) * inside
    return (q0 + s[:, None] * dq, sd[:, None] * dq / duration,
            sdd[:, None] * dq / duration**2, duration)


def cartesian_line(a_T_start: np.ndarray, a_T_goal: np.ndarray, duration: float, t,
                   profile: str = "quintic") -> np.ndarray:
    """Poses ``(len(t), 4, 4)`` along a straight line with geodesic orientation blending.

    ``profile`` is the time scaling of the path parameter: ``"quintic"``, ``"cubic"`` or
    ``"linear"``.
    """
    scalers = {"quintic": quintic, "cubic": cubic}
    t = np.atleast_1d(np.asarray(t, float))
    if profile == "linear":
        s = np.clip(t / duration, 0, 1)
    elif profile in scalers:
        s = scalers[profile](0.0, 1.0, duration, t)[0][:, 0]
    else:
        raise ValueError(f"profile must be quintic, cubic or linear, got {profile!r}")
    rots = Rotation.from_matrix(np.stack([a_T_start[:3, :3], a_T_goal[:3, :3]]))
    out = np.tile(np.eye(4), (len(t), 1, 1))
    out[:, :3, :3] = Slerp([0.0, 1.0], rots)(s).as_matrix()
    out[:, :3, 3] = a_T_start[:3, 3] + s[:, None] * (a_T_goal[:3, 3] - a_T_start[:3, 3])
    return out

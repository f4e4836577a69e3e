"""Reachable workspace, manipulability and dexterity maps (the thesis's Figure 3.4).

For a grid of tool points in the X–Y plane (at a height z) or the X–Z plane (y = 0) the
closed-form IK gives every joint solution; each is scored by the tool-point Jacobian
``J_v`` (3×5):

- manipulability (Yoshikawa): ``w = √det(J_v J_vᵀ)`` (m³ per rad³);
- dexterity: the inverse condition number ``σ_min / σ_max`` of ``J_v``, in [0, 1].

``J_v`` is computed in closed form and vectorised (each column is ``axis × (p − o_j)``);
a test checks it against Pinocchio. A point keeps its best-scoring solution over the
branches and, when ``pitch`` is None, over a grid of tool pitches.

References
----------
T. Yoshikawa, "Manipulability of robotic mechanisms", Int. J. Robotics Research 4(2), 1985,
doi:10.1177/027836498500400201.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eyehand.robot import ik_analytic
from eyehand.robot import model as arm


def joint_origins_batch(q: np.ndarray) -> np.ndarray:
    """Positions ``(N, 4, 3)`` of the pitch axes' points (shoulder, elbow, wrist) and of the
    tool point, for joint vectors ``(N, 5)``."""
    q = np.atleast_2d(q)
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    angles = np.cumsum(q[:, 1:4], axis=1)
    lengths = [arm.UPPER_ARM, arm.FOREARM, arm.WRIST_TO_TOOL]
    u = np.zeros((len(q), 4))
    v = np.full((len(q), 4), arm.SHOULDER_HEIGHT)
    for k in range(3):
        u[:, k + 1] = u[:, k] + lengths[k] * np.sin(angles[:, k])
        v[:, k + 1] = v[:, k] + lengths[k] * np.cos(angles[:, k])
    return np.stack([u * c1[:, None], u * s1[:, None], v], axis=2)


def position_jacobian_batch(q: np.ndarray) -> np.ndarray:
    """Tool-point Jacobian ``J_v`` ``(N, 3, 5)`` in the base frame, for ``q`` ``(N, 5)``."""
    q = np.atleast_2d(q)
    pts = joint_origins_batch(q)
    tool = pts[:, 3]
    jac = np.zeros((len(q), 3, 5))
    jac[:, :, 0] = np.cross([0.0, 0.0, 1.0], tool)
    pitch_axis = np.stack([-np.sin(q[:, 0]), np.cos(q[:, 0]), np.zeros(len(q))], axis=1)
    for j in range(3):
        jac[:, :, j + 1] = np.cross(pitch_axis, tool - pts[:, j])
    return jac  # the roll joint turns about the axis through the tool point: column 5 is 0


def manipulability_dexterity(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Yoshikawa manipulability and inverse condition number of ``J_v``, each ``(N,)``."""
    sigma = np.linalg.svd(position_jacobian_batch(q), compute_uv=False)
    return np.prod(sigma, axis=1), sigma[:, -1] / np.maximum(sigma[:, 0], 1e-300)


@dataclass(frozen=True)
class WorkspaceMap:
    """Manipulability and dexterity on a grid (NaN where unreachable)."""

    plane: str
    axis1: np.ndarray
    axis2: np.ndarray
    level: float
    manipulability: np.ndarray
    dexterity: np.ndarray
    pitch: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def reachable_fraction(self) -> float:
        return float(np.mean(np.isfinite(self.manipulability)))

    def to_dict(self) -> dict:
        reach = np.isfinite(self.manipulability)
        best = np.nanargmax(np.where(reach, self.manipulability, -1)) if reach.any() else None
        out = {"plane": self.plane, "level_m": self.level,
               "extent_m": [float(self.axis1[0]), float(self.axis1[-1]),
                            float(self.axis2[0]), float(self.axis2[-1])],
               "shape": list(self.manipulability.shape),
               "reachable_fraction": self.reachable_fraction, **self.meta}
        if best is not None:
            i, j = np.unravel_index(best, self.manipulability.shape)
            out.update(max_manipulability=float(self.manipulability[i, j]),
                       max_manipulability_at_m=[float(self.axis1[j]), float(self.axis2[i])],
                       mean_dexterity=float(np.nanmean(self.dexterity)),
                       max_dexterity=float(np.nanmax(self.dexterity)))
        return out


def workspace_map(plane: str = "xy", level: float | None = None, extent: float = 0.45,
                  n: int = 91, pitch: float | None = None, n_pitch: int = 25) -> WorkspaceMap:
    """Manipulability and dexterity maps over a square grid of tool points.

    Parameters
    ----------
    plane : {"xy", "xz"}
        X–Y at height ``level`` (default: shoulder height), or X–Z at y = ``level`` (default 0).
    extent : float
        Half-width of the grid (m); the X–Z grid spans z in [−extent, extent] + shoulder height.
    n : int
        Grid points per side.
    pitch : float, optional
        Tool pitch (rad) for every point; None keeps the best over ``n_pitch`` pitches in
        [−π/2, π/2] at each point.
    """
    if plane not in ("xy", "xz"):
        raise ValueError(f"plane must be 'xy' or 'xz', got {plane!r}")
    if n < 2 or extent <= 0:
        raise ValueError(f"need n >= 2 and extent > 0, got n={n}, extent={extent}")
    axis1 = np.linspace(-extent, extent, n)
    if plane == "xy":
        level = arm.SHOULDER_HEIGHT if level is None else float(level)
        axis2 = axis1.copy()
        g1, g2 = np.meshgrid(axis1, axis2)
        pts = np.stack([g1.ravel(), g2.ravel(), np.full(g1.size, level)], axis=1)
    else:
        level = 0.0 if level is None else float(level)
        axis2 = axis1 + arm.SHOULDER_HEIGHT
        g1, g2 = np.meshgrid(axis1, axis2)
        pts = np.stack([g1.ravel(), np.full(g1.size, level), g2.ravel()], axis=1)
    pitches = [pitch] if pitch is not None else np.linspace(-np.pi / 2, np.pi / 2, n_pitch)
    best_w = np.full(len(pts), np.nan)
    best_d = np.full(len(pts), np.nan)
    best_p = np.full(len(pts), np.nan)
    # The roll joint moves neither the tool point nor J_v: leave its range open.
    limits = arm.JOINT_LIMITS.copy()
    limits[4] = (-2 * np.pi, 2 * np.pi)
    for ph in pitches:
        q, valid, _ = ik_analytic.solve_batch(pts, np.full(len(pts), ph), np.zeros(len(pts)),
                                              limits)
        for k in range(q.shape[1]):
            rows = np.flatnonzero(valid[:, k])
            if rows.size == 0:
                continue
            w, d = manipulability_dexterity(q[rows, k])
            better = ~(w <= best_w[rows])  # NaN-aware: any solution beats none
            best_w[rows[better]] = w[better]
            best_d[rows[better]] = d[better]
            best_p[rows[better]] = ph
    shape = (n, n)
    return WorkspaceMap(plane, axis1, axis2, level, best_w.reshape(shape), best_d.reshape(shape),
                        best_p.reshape(shape),
                        {"pitch_rad": None if pitch is None else float(pitch),
                         "pitches_searched": len(pitches)})


@dataclass(frozen=True)
class Workspace:
    """Tool points of random configurations within the limits, and their extent."""

    points: np.ndarray
    max_reach_from_shoulder: float
    z_range: tuple[float, float]
    max_radius: float

    def to_dict(self) -> dict:
        return {"samples": len(self.points),
                "max_reach_from_shoulder_m": self.max_reach_from_shoulder,
                "z_range_m": list(self.z_range), "max_radius_m": self.max_radius}


def reachable_workspace(n: int = 20000, seed: int = 0) -> Workspace:
    """Sample the reachable workspace of the tool point (uniform in joint space)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.JOINT_LIMITS[:, 0], arm.JOINT_LIMITS[:, 1], size=(n, 5))
    pts = joint_origins_batch(q)[:, 3]
    shoulder = np.array([0.0, 0.0, arm.SHOULDER_HEIGHT])
    return Workspace(pts, float(np.linalg.norm(pts - shoulder, axis=1).max()),
                     (float(pts[:, 2].min()), float(pts[:, 2].max())),
                     float(np.hypot(pts[:, 0], pts[:, 1]).max()))

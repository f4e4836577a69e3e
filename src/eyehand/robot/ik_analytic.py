"""Closed-form inverse kinematics of the 5-DOF arm (yaw, three parallel pitches, roll).

A target is the tool point ``p = (x, y, z)`` (m, base frame) plus the tool *pitch* θ and
*roll* ρ (rad), defined in the world so that they do not depend on the solution branch.
With ``α = atan2(y, x)`` the target's azimuth and ``r̂ = (cos α, sin α, 0)``:

- the approach axis (tool z) is ``a = cos θ · r̂ − sin θ · ẑ`` — θ = 0 points the tool
  horizontally away from the base axis, θ = π/2 points it straight down;
- the tool orientation is ``base_R_tool = Rz(α) · Ry(θ + π/2) · Rz(ρ)``.

A 5-DOF arm cannot take any orientation: the approach axis must lie in the vertical plane
through the base axis and the tool point, which is why the target has two angles, not three.

Solution branches: base *front* (``q1 = α``) or *back* (``q1 = α ± π``, the arm leans over
backwards), times elbow *up* or *down* — up to four. Each is checked against the joint
limits; a target with no valid branch gets a reason.

The same algebra runs vectorised over ``(N,)`` targets in :func:`solve_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eyehand.robot import model as arm

BRANCHES = (("front", "up"), ("front", "down"), ("back", "up"), ("back", "down"))
#: Reason codes of :func:`solve_batch`.
OK, OUT_OF_REACH, JOINT_LIMITS = 0, 1, 2
#: A tool point closer than this to the base axis (m) leaves the arm's plane to the caller.
_ON_AXIS = 1e-9
#: Round-off allowance at the joint limits (rad): a solution that far outside is clipped in.
LIMIT_TOL = 1e-9
#: Orientation error (rad) :func:`solve_pose` accepts. A pose the arm takes exactly comes
#: back within ~1e-12 (round-off through atan2 and the rotation product); anything larger
#: is an orientation 5 joints cannot take (the approach axis out of the arm's plane).
ORIENTATION_TOL = 1e-6


@dataclass(frozen=True)
class IKSolution:
    """All valid joint solutions of one target, or why there is none.

    ``solutions`` is ``(k, 5)`` rad (k = 0..4), ``branches`` names each row
    (``"front/up"``, ...), ``reason`` is None when k > 0. ``orientation_error`` (rad) is
    the rotation left between the pose asked of :func:`solve_pose` and the nearest pose
    the arm can take (0 for task targets, which are always in the arm's plane).
    """

    solutions: np.ndarray
    branches: tuple[str, ...]
    reason: str | None
    orientation_error: float = 0.0

    @property
    def ok(self) -> bool:
        return len(self.solutions) > 0

    def closest_to(self, q_ref: np.ndarray) -> np.ndarray:
        """The solution nearest ``q_ref`` (Euclidean in joint space)."""
        if not self.ok:
            raise ValueError(f"no IK solution: {self.reason}")
        return self.solutions[np.argmin(np.linalg.norm(self.solutions - q_ref, axis=1))]

    def to_dict(self) -> dict:
        return {"solutions": self.solutions.tolist(), "branches": list(self.branches),
                "reason": self.reason, "orientation_error_rad": self.orientation_error}


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def pose_from_task(p, pitch: float, roll: float, azimuth: float = 0.0) -> np.ndarray:
    """``base_T_tool`` (4×4) of a task target (see the module docstring); ``azimuth`` is the
    arm plane's, used only when the tool point is on the base axis."""
    p = np.asarray(p, dtype=float)
    alpha = np.arctan2(p[1], p[0]) if np.hypot(p[0], p[1]) > _ON_AXIS else azimuth
    b = pitch + np.pi / 2
    ca, sa, cb, sb, cr, sr = np.cos(alpha), np.sin(alpha), np.cos(b), np.sin(b), np.cos(roll), np.sin(roll)
    rz_a = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry_b = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz_r = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    out = np.eye(4)
    out[:3, :3] = rz_a @ ry_b @ rz_r
    out[:3, 3] = p
    return out


def task_from_pose(base_T_tool: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Inverse of :func:`pose_from_task`: ``(p, pitch, roll)`` of a reachable-type pose.

    The orientation is projected on the arm's plane; a pose whose approach axis leaves that
    plane has no exact 5-DOF solution, and the result is the nearest in-plane target. On the
    base axis the plane is taken at azimuth 0; :func:`solve_pose` handles that case fully.
    """
    return _task_from_pose(base_T_tool, None)


def _task_from_pose(base_T_tool: np.ndarray, azimuth: float | None):
    p = base_T_tool[:3, 3].copy()
    rot = base_T_tool[:3, :3]
    alpha = np.arctan2(p[1], p[0]) if np.hypot(p[0], p[1]) > _ON_AXIS else (azimuth or 0.0)
    r_hat = np.array([np.cos(alpha), np.sin(alpha), 0.0])
    a = rot[:, 2]
    pitch = float(np.arctan2(-a[2], a @ r_hat))
    r0 = pose_from_task(p, pitch, 0.0, alpha)[:3, :3]
    rr = r0.T @ rot
    roll = float(np.arctan2(rr[1, 0], rr[0, 0]))
    return p, pitch, roll


def solve_batch(p, pitch, roll, limits: np.ndarray | None = None, azimuth=0.0):
    """Vectorised analytic IK over N targets.

    Parameters
    ----------
    p : (N, 3) array_like
        Tool points (m).
    pitch, roll : (N,) array_like
        Tool pitch and roll (rad), as in the module docstring.
    limits : (5, 2) ndarray, optional
        Joint limits; :data:`eyehand.robot.model.JOINT_LIMITS` by default.
    azimuth : float or (N,) array_like
        Azimuth of the arm's plane for tool points on the base axis (elsewhere the point
        fixes it).

    Returns
    -------
    q : (N, 4, 5) ndarray
        Joint solutions for the branches :data:`BRANCHES` (NaN where out of reach).
    valid : (N, 4) bool ndarray
        Branch reachable and inside the limits.
    reason : (N,) int ndarray
        :data:`OK`, :data:`OUT_OF_REACH` (wrist point outside the annulus the upper arm and
        forearm sweep) or :data:`JOINT_LIMITS` (reachable, but every branch breaks a limit).
    """
    p = np.atleast_2d(np.asarray(p, dtype=float))
    n = len(p)
    pitch = np.broadcast_to(np.asarray(pitch, dtype=float), (n,))
    roll = np.broadcast_to(np.asarray(roll, dtype=float), (n,))
    limits = arm.JOINT_LIMITS if limits is None else np.asarray(limits, dtype=float)
    l2, l3, lt, h = arm.UPPER_ARM, arm.FOREARM, arm.WRIST_TO_TOOL, arm.SHOULDER_HEIGHT

    r = np.hypot(p[:, 0], p[:, 1])
    alpha = np.where(r > _ON_AXIS, np.arctan2(p[:, 1], p[:, 0]),
                     np.broadcast_to(np.asarray(azimuth, dtype=float), (n,)))
    radial = r - lt * np.cos(pitch)          # wrist point along r̂
    v = p[:, 2] + lt * np.sin(pitch) - h     # wrist point above the shoulder axis
    cos_q3 = (radial**2 + v**2 - l2**2 - l3**2) / (2 * l2 * l3)
    # Round-off can put an exactly stretched target a hair past ±1.
    reach = np.abs(cos_q3) <= 1 + 1e-12
    q3_mag = np.arccos(np.clip(cos_q3, -1, 1))

    q = np.full((n, 4, 5), np.nan)
    for k, (base, elbow) in enumerate(BRANCHES):
        s = 1.0 if base == "front" else -1.0
        q1 = alpha if base == "front" else _wrap(alpha + np.pi)
        q3 = q3_mag if elbow == "up" else -q3_mag
        u = s * radial
        q2 = np.arctan2(u, v) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
        phi = s * (pitch + np.pi / 2)        # q2 + q3 + q4 = angle of a from +z in the plane
        q4 = _wrap(phi - q2 - q3)
        q5 = _wrap(roll if base == "front" else roll - np.pi)
        # The roll range spans less than 2π: if the wrapped angle misses it, one turn the
        # other way may land inside.
        q5 = np.where(q5 > limits[4, 1] + LIMIT_TOL, q5 - 2 * np.pi, q5)
        q5 = np.where(q5 < limits[4, 0] - LIMIT_TOL, q5 + 2 * np.pi, q5)
        q[:, k] = np.stack([q1, _wrap(q2), q3, q4, q5], axis=1)
    q[~reach] = np.nan
    inside = np.all((q >= limits[:, 0] - LIMIT_TOL) & (q <= limits[:, 1] + LIMIT_TOL), axis=2)
    q = np.where(np.isnan(q), q, np.clip(q, limits[:, 0], limits[:, 1]))
    valid = inside & reach[:, None]
    reason = np.where(valid.any(axis=1), OK, np.where(reach, JOINT_LIMITS, OUT_OF_REACH))
    return q, valid, reason


_LIMIT_LIST = arm.JOINT_LIMITS.tolist()


def _wrap_scalar(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _solve_scalar(x: float, y: float, z: float, pitch: float, roll: float, limits,
                  azimuth: float = 0.0) -> tuple:
    """The algebra of :func:`solve_batch` for one target in plain floats (no array
    overhead); returns ``(rows, reach_ok)`` with rows ``[(branch, q, inside)]``."""
    l2, l3, lt, h = arm.UPPER_ARM, arm.FOREARM, arm.WRIST_TO_TOOL, arm.SHOULDER_HEIGHT
    r = math.hypot(x, y)
    alpha = math.atan2(y, x) if r > _ON_AXIS else azimuth
    radial = r - lt * math.cos(pitch)
    v = z + lt * math.sin(pitch) - h
    cos_q3 = (radial * radial + v * v - l2 * l2 - l3 * l3) / (2 * l2 * l3)
    if abs(cos_q3) > 1 + 1e-12:
        return [], False
    q3_mag = math.acos(max(-1.0, min(1.0, cos_q3)))
    rows = []
    for name, (base, elbow) in zip(("front/up", "front/down", "back/up", "back/down"), BRANCHES):
        s = 1.0 if base == "front" else -1.0
        q1 = alpha if base == "front" else _wrap_scalar(alpha + math.pi)
        q3 = q3_mag if elbow == "up" else -q3_mag
        q2 = math.atan2(s * radial, v) - math.atan2(l3 * math.sin(q3), l2 + l3 * math.cos(q3))
        q4 = _wrap_scalar(s * (pitch + math.pi / 2) - q2 - q3)
        q5 = _wrap_scalar(roll if base == "front" else roll - math.pi)
        if q5 > limits[4][1] + LIMIT_TOL:
            q5 -= 2 * math.pi
        elif q5 < limits[4][0] - LIMIT_TOL:
            q5 += 2 * math.pi
        q = (q1, _wrap_scalar(q2), q3, q4, q5)
        inside = all(lo - LIMIT_TOL <= qi <= hi + LIMIT_TOL for qi, (lo, hi) in zip(q, limits))
        if inside:
            q = tuple(min(max(qi, lo), hi) for qi, (lo, hi) in zip(q, limits))
        rows.append((name, q, inside))
    return rows, True


def solve(p, pitch: float, roll: float = 0.0, limits: np.ndarray | None = None,
          azimuth: float = 0.0) -> IKSolution:
    """Every valid joint solution of one target, or the reason there is none.

    Same algebra and branch order (:data:`BRANCHES`) as :func:`solve_batch`, in scalar
    floats so that one call costs microseconds. ``azimuth`` is the arm plane's, used only
    for a tool point on the base axis.
    """
    try:
        x, y, z = (float(c) for c in p)
        pitch, roll = float(pitch), float(roll)
    except (TypeError, ValueError):
        raise ValueError(f"p must be a finite (3,) tool point in m, got {p!r}") from None
    if not all(map(math.isfinite, (x, y, z))):
        raise ValueError(f"p must be a finite (3,) tool point in m, got {p!r}")
    if not (math.isfinite(pitch) and math.isfinite(roll)):
        raise ValueError(f"pitch and roll must be finite, got {pitch}, {roll}")
    if limits is None:
        limits, limit_list = arm.JOINT_LIMITS, _LIMIT_LIST
    else:
        limits = np.asarray(limits, dtype=float)
        limit_list = limits.tolist()
    rows, reach = _solve_scalar(x, y, z, pitch, roll, limit_list, float(azimuth))
    good = [(name, q) for name, q, inside in rows if inside]
    if good:
        return IKSolution(np.array([q for _, q in good]), tuple(n for n, _ in good), None)
    if not reach:
        lt, h = arm.WRIST_TO_TOOL, arm.SHOULDER_HEIGHT
        radial = math.hypot(x, y) - lt * math.cos(pitch)
        dist = math.hypot(radial, z + lt * math.sin(pitch) - h)
        reason = (f"out of reach: with pitch {pitch:.4g} rad the wrist point is {dist:.4f} m "
                  f"from the shoulder axis; upper arm + forearm reach "
                  f"[{abs(arm.UPPER_ARM - arm.FOREARM):.4f}, {arm.UPPER_ARM + arm.FOREARM:.4f}] m")
        return IKSolution(np.empty((0, 5)), (), reason)
    parts = []
    for name, row, _ in rows:
        bad = [f"{arm.JOINT_NAMES[j]} {row[j]:.4f} outside [{limits[j, 0]:.4g}, {limits[j, 1]:.4g}]"
               for j in range(5) if not limits[j, 0] <= row[j] <= limits[j, 1]]
        parts.append(f"{name}: " + ", ".join(bad))
    return IKSolution(np.empty((0, 5)), (), "joint limits: " + "; ".join(parts))


def _rotation_angle(a_R_b: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, stable near 0 (from the skew part) and π."""
    c = 0.5 * (np.trace(a_R_b) - 1.0)
    sn = 0.5 * np.linalg.norm([a_R_b[2, 1] - a_R_b[1, 2], a_R_b[0, 2] - a_R_b[2, 0], a_R_b[1, 0] - a_R_b[0, 1]])
    return float(math.atan2(sn, c))


def solve_pose(base_T_tool: np.ndarray, limits: np.ndarray | None = None,
               tol: float = ORIENTATION_TOL) -> IKSolution:
    """Every valid solution for a pose ``base_T_tool``, if the arm can take it.

    A 5-DOF arm keeps its approach axis in the vertical plane through the base axis and
    the tool point; the pose is projected on that plane (:func:`task_from_pose`) and the
    rotation the projection leaves is returned as ``orientation_error``. Beyond ``tol``
    (rad, default :data:`ORIENTATION_TOL`) there is no solution and ``reason`` says by
    how much the pose is out of reach; ``solve(*task_from_pose(pose))`` then gives the
    nearest in-plane target, if that is wanted.

    Off the base axis the plane is fixed by the tool point. On it, the approach axis
    fixes it, if not vertical; if it is, yaw and roll turn about one line and only their
    sum is fixed, so a spread of yaw angles across the base range is tried and every valid
    split returned.
    """
    base_T_tool = np.asarray(base_T_tool, dtype=float)
    p = base_T_tool[:3, 3]
    if math.hypot(p[0], p[1]) > _ON_AXIS:
        candidates = [None]
    else:
        a = base_T_tool[:3, 2]
        if math.hypot(a[0], a[1]) > 1e-9:
            candidates = [math.atan2(a[1], a[0])]
        else:
            lim = arm.JOINT_LIMITS if limits is None else np.asarray(limits, dtype=float)
            candidates = np.linspace(lim[0, 0], lim[0, 1], 9).tolist()
    found, names, reason, kept, errors = [], [], None, [], []
    for alpha in candidates:
        pp, pitch, roll = _task_from_pose(base_T_tool, alpha)
        reached = pose_from_task(pp, pitch, roll, alpha or 0.0)[:3, :3]
        error = _rotation_angle(base_T_tool[:3, :3].T @ reached)
        errors.append(error)
        if error > tol:
            reason = reason or (
                f"orientation out of reach: the nearest pose a 5-DOF arm can take there is "
                f"{error:.3g} rad ({math.degrees(error):.3g}°) away (tolerance {tol:.3g} rad); the "
                "approach axis must lie in the vertical plane through the base axis and the tool point")
            continue
        sol = solve(pp, pitch, roll, limits=limits, azimuth=alpha or 0.0)
        found.extend(sol.solutions)
        names.extend(sol.branches)
        kept.extend([error] * len(sol.solutions))
        reason = reason or sol.reason
    if found:
        return IKSolution(np.array(found), tuple(names), None, max(kept))
    if candidates != [None]:
        reason = f"on the base axis: {reason}"
    return IKSolution(np.empty((0, 5)), (), reason, min(errors))


def solve_path(poses: np.ndarray, q_start: np.ndarray) -> np.ndarray:
    """Joint path ``(N, 5)`` through poses ``(N, 4, 4)``, each the solution nearest the
    previous one (so the path stays on one branch); raises ``ValueError`` naming the
    first unreachable pose."""
    q_prev = np.asarray(q_start, dtype=float)
    out = np.empty((len(poses), 5))
    for k, pose in enumerate(poses):
        sol = solve_pose(pose)
        if not sol.ok:
            raise ValueError(f"pose {k} of {len(poses)} unreachable: {sol.reason}")
        q_prev = out[k] = sol.closest_to(q_prev)
    return out

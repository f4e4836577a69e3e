"""Joint-space servo laws for an arm that carries (eye-in-hand) or is watched by
(eye-to-hand) the camera.

The feature Jacobian with respect to the joints is ``J_s = L c_V_e e_J`` eye-in-hand
(``e_J``: the arm Jacobian in the end-effector frame, the body twist) and
``J_s = −L c_V_b b_J`` eye-to-hand (``b_J``: the spatial Jacobian of the end-effector in the
base frame b, reference point at b's origin; the minus sign because the target moves,
not the camera). Nothing here knows which arm it is.

The one-stage law ``q̇ = −λ J_s⁺ e`` minimises the feature-error rate over what the arm
can actually do. The two-stage route (a 6-D camera twist ``−λ L⁺ e``, then the arm's
pseudo-inverse) projects the twist onto the arm's reachable directions without looking
at the features, so with fewer than 6 joints it stalls at a larger residual.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part II: Advanced approaches",
IEEE Robotics & Automation Magazine 14(1), 2007, section "Eye-in-hand and eye-to-hand".
doi:10.1109/MRA.2007.339609
"""

from __future__ import annotations

import numpy as np

from eyehand.servo.laws import apply_gain, gain_value, pinv_apply
from eyehand.servo.se3 import twist_transform


def eye_in_hand_jacobian(L, c_T_e, e_J) -> np.ndarray:
    """``L c_V_e e_J`` ``(m, n)``: feature rate per joint rate, camera on the wrist."""
    return np.asarray(L) @ (twist_transform(c_T_e) @ np.asarray(e_J))


def eye_to_hand_jacobian(L, c_T_b, b_J) -> np.ndarray:
    """``−L c_V_b b_J`` ``(m, n)``: feature rate per joint rate, camera fixed in the world,
    features carried by the end-effector."""
    return -np.asarray(L) @ (twist_transform(c_T_b) @ np.asarray(b_J))


def clamp_joint_velocity(J, e_dot, q, dq, q_limits, dt: float, dq_max=None) -> np.ndarray:
    """Keep a joint step inside the joint limits and the speed limits.

    Joints whose step ``dq * dt`` would cross a limit are stopped at the limit and the
    rest re-solve ``J dq = e_dot`` without them (an active set, at most n passes), so the
    free joints make up for the blocked ones. Then the whole vector is scaled so that
    every ``|dq_i| <= dq_max_i``, which keeps its direction.

    Parameters
    ----------
    J : (m, n) task Jacobian; e_dot : (m,) wanted task rate (``J dq ≈ e_dot``)
    q, dq : (n,) joint positions (rad) and the unclamped joint velocity (rad/s)
    q_limits : (n, 2) lower and upper limits, rad
    dt : float, control period, s
    dq_max : float or (n,) array, rad/s, optional
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float).copy()
    lim = np.asarray(q_limits, dtype=float)
    n = q.size
    free = np.ones(n, dtype=bool)
    fixed_dq = np.zeros(n)
    for _ in range(n):
        nxt = q + dq * dt
        hit = free & ((nxt < lim[:, 0]) | (nxt > lim[:, 1]))
        if not hit.any():
            break
        fixed_dq[hit] = (np.clip(nxt[hit], lim[hit, 0], lim[hit, 1]) - q[hit]) / dt
        free &= ~hit
        dq = fixed_dq.copy()
        if free.any():
            rhs = e_dot - J[:, ~free] @ fixed_dq[~free]
            dq[free] = pinv_apply(J[:, free], rhs)
    if dq_max is not None:
        ratio = np.max(np.abs(dq) / np.broadcast_to(np.asarray(dq_max, dtype=float), (n,)))
        if ratio > 1.0:
            dq /= ratio
    return dq


def one_stage_joint_velocity(J_s, e, gain, q=None, q_limits=None, dt=None, dq_max=None) -> np.ndarray:
    """``q̇ = −λ J_s⁺ e``, then clamped to joint and speed limits when they are given.

    Parameters
    ----------
    J_s : (m, n) feature Jacobian, :func:`eye_in_hand_jacobian` or :func:`eye_to_hand_jacobian`
    e : (m,) feature error ``s − s*``
    gain : float or AdaptiveGain
    q, q_limits, dt, dq_max : see :func:`clamp_joint_velocity`
    """
    e = np.asarray(e, dtype=float)
    dq = pinv_apply(J_s, e)
    # ViSP evaluates an adaptive λ on ‖J_s⁺ e‖∞, the joint velocity before the gain.
    lam = gain_value(gain, dq)
    e_dot, dq = -lam * e, -lam * dq
    if q_limits is None:
        return _scale(dq, dq_max)
    return clamp_joint_velocity(J_s, e_dot, q, dq, q_limits, dt, dq_max)


def two_stage_joint_velocity(L_hat, c_T_e, e_J, e, gain, dq_max=None) -> np.ndarray:
    """The route the one-stage law replaces: ``v_c = −λ L̂⁺ e``, then
    ``q̇ = (c_V_e e_J)⁺ v_c`` (eye-in-hand)."""
    e = np.asarray(e, dtype=float)
    v_c = apply_gain(gain, pinv_apply(L_hat, e))
    dq = pinv_apply(twist_transform(c_T_e) @ np.asarray(e_J), v_c)
    return _scale(dq, dq_max)


def _scale(dq, dq_max):
    if dq_max is None:
        return dq
    ratio = np.max(np.abs(dq) / np.broadcast_to(np.asarray(dq_max, dtype=float), dq.shape))
    return dq / ratio if ratio > 1.0 else dq

"""Rigid-body algebra for servoing: θu rotations, the SE(3) exponential, twist transforms.

Poses are 4×4 homogeneous matrices ``a_T_b`` (frame b into frame a); twists are
``[vx, vy, vz, wx, wy, wz]``. Scalar work uses :mod:`math` because these functions sit
inside control loops that run at tens of kHz.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches",
IEEE Robotics & Automation Magazine 13(4), 2006. doi:10.1109/MRA.2006.250573
"""

from __future__ import annotations

import math

import numpy as np

_EYE3 = np.eye(3)


def skew(w) -> np.ndarray:
    """The 3×3 matrix ``[w]×`` with ``[w]× p = w × p``."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def matrix_from_theta_u(theta_u) -> np.ndarray:
    """Rotation matrix from a θu vector (axis times angle in rad), by Rodrigues' formula."""
    w = np.asarray(theta_u, dtype=float)
    theta = math.sqrt(float(w @ w))
    W = skew(w)
    if theta < 1e-8:
        # second-order Taylor: exact to double precision below 1e-8 rad
        return _EYE3 + W + 0.5 * (W @ W)
    a = math.sin(theta) / theta
    b = (1.0 - math.cos(theta)) / (theta * theta)
    return _EYE3 + a * W + b * (W @ W)


def theta_u_from_matrix(R) -> np.ndarray:
    """θu vector (axis times angle, angle in [0, π]) of a rotation matrix.

    Stable near 0 and near π, where ``acos`` and the antisymmetric part lose precision.
    """
    R = np.asarray(R, dtype=float)
    asym = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * math.sqrt(float(asym @ asym))
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < 1e-8:
        return 0.5 * asym
    if theta < math.pi - 1e-4:
        return (theta / (2.0 * s)) * asym
    # Near π the antisymmetric part vanishes: read the axis from the symmetric part,
    # (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ, and take the sign from the antisymmetric part.
    B = 0.5 * (R + R.T) - c * _EYE3
    i = int(np.argmax(np.diag(B)))
    u = B[:, i] / math.sqrt(max(B[i, i], 1e-300) * (1.0 - c))
    if float(u @ asym) < 0.0:
        u = -u
    return theta * u


def pose_from_translation_theta_u(t, theta_u) -> np.ndarray:
    """4×4 pose from a translation (m) and a θu rotation (rad)."""
    T = np.eye(4)
    T[:3, :3] = matrix_from_theta_u(theta_u)
    T[:3, 3] = np.asarray(t, dtype=float)
    return T


def inv_pose(a_T_b) -> np.ndarray:
    """``b_T_a`` from ``a_T_b`` using the rotation's transpose (no general inverse)."""
    a_T_b = np.asarray(a_T_b, dtype=float)
    R = a_T_b[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = -R.T @ a_T_b[:3, 3]
    return T


def exp_twist(xi) -> np.ndarray:
    """SE(3) exponential of a twist increment ``xi = [v, w] * dt`` as a 4×4 pose.

    The result is the displacement of a frame that moves with the constant body twist
    ``[v, w]`` (expressed in its own frame) for time ``dt``: ``a_T_b(t+dt) = a_T_b(t) @
    exp_twist(twist * dt)``.
    """
    xi = np.asarray(xi, dtype=float)
    v, w = xi[:3], xi[3:]
    theta = math.sqrt(float(w @ w))
    W = skew(w)
    W2 = W @ W
    if theta < 1e-6:
        # Taylor series to third order; the truncation error is below 1e-18 here.
        a, b, c = 1.0 - theta**2 / 6.0, 0.5 - theta**2 / 24.0, 1.0 / 6.0 - theta**2 / 120.0
    else:
        st, ct = math.sin(theta), math.cos(theta)
        a = st / theta
        b = (1.0 - ct) / theta**2
        c = (theta - st) / theta**3
    T = np.eye(4)
    T[:3, :3] = _EYE3 + a * W + b * W2
    T[:3, 3] = (_EYE3 + b * W + c * W2) @ v
    return T


def twist_transform(a_T_b) -> np.ndarray:
    """The 6×6 velocity twist transform ``a_V_b = [[R, [t]×R], [0, R]]``.

    It maps a twist of a rigid body expressed in frame b (reference point at b's origin)
    to the same motion expressed in frame a (reference point at a's origin).
    """
    a_T_b = np.asarray(a_T_b, dtype=float)
    R = a_T_b[:3, :3]
    V = np.zeros((6, 6))
    V[:3, :3] = R
    V[3:, 3:] = R
    V[:3, 3:] = skew(a_T_b[:3, 3]) @ R
    return V

"""The arm's standard Denavit–Hartenberg table and forward kinematics from it.

``T_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)`` with ``θ_i = q_i + offset_i`` and
``base_T_tool = T_1 · T_2 · T_3 · T_4 · T_5`` (the thesis's ``T05``). The table is derived
from the URDF's zero pose (arm straight up, pitch axes along base y): frame 5 coincides with
the URDF's tool frame, so both give the same ``base_T_tool`` (tested against Pinocchio).
"""

from __future__ import annotations

import numpy as np

from eyehand.robot import model as arm

#: Rows (a, alpha, d, theta_offset) in m and rad, one per joint.
DH_TABLE = np.array([
    [0.0, -np.pi / 2, arm.SHOULDER_HEIGHT, 0.0],
    [arm.UPPER_ARM, 0.0, 0.0, -np.pi / 2],
    [arm.FOREARM, 0.0, 0.0, 0.0],
    [0.0, np.pi / 2, 0.0, np.pi / 2],
    [0.0, 0.0, arm.WRIST_TO_TOOL, 0.0],
])


def dh_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """One standard DH link transform ``Rz(θ) Tz(d) Tx(a) Rx(α)`` (4×4)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_forward(q, table: np.ndarray = DH_TABLE) -> list[np.ndarray]:
    """Frames ``base_T_1 ... base_T_5`` (list of 4×4) for joints ``q`` (5,) rad."""
    q = arm.check_joints(q)
    frames, current = [], np.eye(4)
    for (a, alpha, d, offset), qi in zip(table, q):
        current = current @ dh_transform(a, alpha, d, qi + offset)
        frames.append(current)
    return frames


def dh_tool_pose(q, table: np.ndarray = DH_TABLE) -> np.ndarray:
    """``base_T_tool`` from the DH table (= ``T05``)."""
    return dh_forward(q, table)[-1]

"""The arm as data: joint names, limits, link lengths, masses, servo constants, the URDF.

A 5-DOF arm of the SO-101 / Braccio class — base yaw, shoulder pitch, elbow pitch, wrist
pitch, wrist roll — plus a one-jaw gripper. Distances, limits and total mass follow the
public SO-101 model (TheRobotStudio SO-ARM100, Apache-2.0); servo constants are those of the
Feetech STS3215 (4096 ticks/rev, about 3 N·m peak, rotor inertia reflected at the joint).

Zero configuration: the arm stands straight up along +z of the base, the tool approach axis
(tool z) points up, the jaws close along tool x and the pitch joints turn about base y.
Positive pitch leans the arm forward toward base +x.

Geometry is primitive (boxes and cylinders) and every link carries a full inertial, so
Pinocchio and PyBullet read the same mass matrix.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll",
)
GRIPPER_JOINT_NAME = "gripper"
RAIL_JOINT_NAME = "rail"
TOOL_FRAME = "tool"
LINK_NAMES: tuple[str, ...] = (
    "base_link", "shoulder_link", "upper_arm_link", "lower_arm_link", "wrist_link",
    "gripper_link", "jaw_link",
)

#: Distance (m) from each joint's origin to the next one along the arm: base→pan,
#: pan→lift, lift→elbow, elbow→wrist pitch, wrist pitch→wrist roll (SO-101 values).
JOINT_OFFSETS = np.array([0.0624, 0.0648, 0.116, 0.135, 0.0637])
#: Tool point past the wrist-roll joint along the approach axis (m).
TOOL_OFFSET = 0.0984
#: Height of the shoulder-pitch axis above the base frame (m).
SHOULDER_HEIGHT = float(JOINT_OFFSETS[0] + JOINT_OFFSETS[1])
UPPER_ARM = float(JOINT_OFFSETS[2])
FOREARM = float(JOINT_OFFSETS[3])
#: Wrist-pitch axis to tool point (m).
WRIST_TO_TOOL = float(JOINT_OFFSETS[4] + TOOL_OFFSET)

#: Joint limits (rad), rows in :data:`JOINT_NAMES` order, columns (lower, upper).
JOINT_LIMITS = np.array([
    [-1.92, 1.92],
    [-1.745, 1.745],
    [-1.69, 1.69],
    [-1.658, 1.658],
    [-2.744, 2.841],
])
#: Gripper jaw angle limits (rad): 0 = jaws parallel, negative closes, positive opens.
GRIPPER_LIMITS = (-0.175, 1.745)

#: STS3215 at 7.4 V: about 0.222 s per 60 degrees -> 4.7 rad/s at the output.
VELOCITY_LIMITS = np.full(5, 4.7)
#: STS3215 peak torque (N·m) per joint.
TORQUE_LIMITS = np.full(5, 3.0)
GRIPPER_TORQUE_LIMIT = 3.0
GRIPPER_VELOCITY_LIMIT = 4.7
TICKS_PER_REV = 4096

#: Rotor inertia reflected at the joint (kg·m²). URDF has no tag for it, so the Pinocchio
#: plant sets it (``model.armature``); PyBullet cannot model it at all.
ARMATURE = 0.028
#: Viscous damping (N·m·s/rad) and Coulomb friction (N·m) of a joint, written to the URDF.
DAMPING = 0.60
FRICTION = 0.052

#: Link masses (kg); they add up to the SO-101's ≈ 0.63 kg.
LINK_MASSES = {
    "base_link": 0.147,
    "shoulder_link": 0.100,
    "upper_arm_link": 0.103,
    "lower_arm_link": 0.104,
    "wrist_link": 0.079,
    "gripper_link": 0.087,
    "jaw_link": 0.012,
}
TOTAL_MASS = float(sum(LINK_MASSES.values()))

#: Gripper geometry (m): jaws are plates of ``jaw_length`` past a palm of ``palm_length``;
#: at jaw angle 0 their inner faces stand ``2 * half_gap`` apart, symmetric about tool x = 0.
GRIPPER_GEOMETRY = {
    "palm_length": 0.03,
    "jaw_length": 0.075,
    "jaw_thickness": 0.005,
    "jaw_width": 0.02,
    "half_gap": 0.018,
}

#: Optional rail under the base (the thesis's "mobile base"): prismatic along base y.
RAIL_LIMITS = (-0.5, 0.5)
RAIL_FORCE_LIMIT = 50.0
RAIL_VELOCITY_LIMIT = 0.5
RAIL_DAMPING = 1.0
RAIL_CARRIAGE_MASS = 0.5


def urdf_path(rail: bool = False) -> Path:
    """Path of the shipped URDF: ``arm5.urdf``, or ``arm5_rail.urdf`` with the rail."""
    name = "arm5_rail.urdf" if rail else "arm5.urdf"
    return Path(str(resources.files("eyehand.robot") / "data" / name))


def clamp_joints(q: np.ndarray) -> np.ndarray:
    """Clip a ``(..., 5)`` joint vector into :data:`JOINT_LIMITS`."""
    return np.clip(np.asarray(q, dtype=float), JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])


def within_limits(q: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """True where every joint of a ``(..., 5)`` vector lies within the limits (± ``tol``)."""
    q = np.asarray(q, dtype=float)
    return np.all((q >= JOINT_LIMITS[:, 0] - tol) & (q <= JOINT_LIMITS[:, 1] + tol), axis=-1)


def check_joints(q, name: str = "q") -> np.ndarray:
    """Return ``q`` as a finite ``(5,)`` float array or raise ``ValueError`` naming it."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (5,):
        raise ValueError(f"{name} must have shape (5,) (one angle per joint), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr

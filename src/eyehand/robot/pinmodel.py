"""Load the arm into Pinocchio: the full model, or the 5-joint arm with the gripper locked.

Control and kinematics work on the five arm joints; the gripper jaw is a separate, light
mechanism, so it is locked (at ``gripper`` rad) with :func:`pinocchio.buildReducedModel`.
The rail variant keeps its prismatic joint first: ``q = [rail, q1..q5]``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from eyehand.robot import model as arm


@lru_cache(maxsize=8)
def _full(rail: bool) -> pin.Model:
    return pin.buildModelFromUrdf(str(arm.urdf_path(rail)))


def load_full_model(rail: bool = False) -> pin.Model:
    """The URDF as Pinocchio reads it, gripper joint included (a fresh copy)."""
    return pin.Model(_full(rail))


def load_arm_model(rail: bool = False, gripper: float = 0.0, armature: float | None = None,
                   tool_mass: float = 0.0) -> pin.Model:
    """The arm joints only (gripper locked at ``gripper`` rad).

    Parameters
    ----------
    rail : bool
        Include the prismatic rail under the base (first coordinate).
    gripper : float
        Jaw angle at which the gripper is locked (rad).
    armature : float, optional
        Rotor inertia reflected at each revolute joint (kg·m²); ``model.armature`` is left at
        zero when None. The rail gets none.
    tool_mass : float
        A point mass (kg) added at the tool point (a payload), 0 for none.
    """
    full = load_full_model(rail)
    q_ref = pin.neutral(full)
    jid = full.getJointId(arm.GRIPPER_JOINT_NAME)
    q_ref[full.idx_qs[jid]] = gripper
    reduced = pin.buildReducedModel(full, [jid], q_ref)
    if armature is not None:
        arma = np.full(reduced.nv, float(armature))
        if rail:
            arma[0] = 0.0
        reduced.armature = arma
    if tool_mass > 0:
        add_tool_payload(reduced, tool_mass)
    return reduced


def add_tool_payload(m: pin.Model, mass: float) -> None:
    """Add a point mass at the tool point to the link that carries it (in place)."""
    frame = m.frames[m.getFrameId(arm.TOOL_FRAME)]
    # A frame's placement is relative to its parent joint, as a joint's inertia is.
    point = pin.Inertia(mass, frame.placement.translation.copy(), np.zeros((3, 3)))
    m.inertias[frame.parentJoint] = m.inertias[frame.parentJoint] + point


def tool_frame_id(m: pin.Model) -> int:
    """Index of the tool frame in ``m``."""
    return m.getFrameId(arm.TOOL_FRAME)

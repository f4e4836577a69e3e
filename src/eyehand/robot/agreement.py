"""Cross-check of the two engines on the shipped URDF: Pinocchio vs PyBullet.

Over random configurations (gripper joint included, rail too for that variant) it compares
the tool frame's pose and the inverse dynamics ``τ(q, q̇, q̈)``. The two read the same file
independently, so agreement checks the URDF (full inertials, principal axes) as much as
either engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from eyehand.robot import model as arm
from eyehand.robot.backends.pybullet import PyBulletSession
from eyehand.robot.pinmodel import load_full_model


@dataclass(frozen=True)
class Agreement:
    """Largest differences between Pinocchio and PyBullet over ``samples`` configurations."""

    samples: int
    rail: bool
    fk_position_max_m: float
    fk_rotation_max_rad: float
    inverse_dynamics_max_nm: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def compare_engines(samples: int = 1000, seed: int = 0, rail: bool = False) -> Agreement:
    """FK and inverse-dynamics differences at ``samples`` random states (within limits;
    velocities and accelerations standard normal, rad/s and rad/s²)."""
    m = load_full_model(rail)
    d = m.createData()
    tool = m.getFrameId(arm.TOOL_FRAME)
    session = PyBulletSession(rail=rail)
    try:
        rng = np.random.default_rng(seed)
        pos_err = rot_err = tau_err = 0.0
        for _ in range(samples):
            q = rng.uniform(m.lowerPositionLimit, m.upperPositionLimit)
            v, a = rng.normal(size=(2, m.nv))
            pin.framesForwardKinematics(m, d, q)
            session.set_movable_state(q)
            pb = session.link_pose(session.tool_link)
            pos_err = max(pos_err, float(np.abs(pb[:3, 3] - d.oMf[tool].translation).max()))
            rot_err = max(rot_err, float(np.linalg.norm(pin.log3(pb[:3, :3].T @ d.oMf[tool].rotation))))
            tau_err = max(tau_err, float(np.abs(session.inverse_dynamics(q, v, a)
                                                - pin.rnea(m, d, q, v, a)).max()))
    finally:
        session.close()
    return Agreement(samples, rail, pos_err, rot_err, tau_err)

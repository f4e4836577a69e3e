"""The PyBullet plant carries the Pinocchio plant's armature: same open-loop motion."""

import numpy as np
import pytest

from eyehand.robot import model as arm
from eyehand.robot.dynamics import ArmDynamics
from eyehand.robot.pinmodel import load_arm_model
from eyehand.robot.plants import PinocchioPlant

pytest.importorskip("pybullet", reason="the PyBullet plant needs pybullet")
from eyehand.robot.backends.pybullet import PyBulletPlant  # noqa: E402

Q0 = np.array([0.2, 0.5, 0.8, 0.4, 0.1])
PAYLOAD = 0.15


def tool_force(t):
    return np.array([0.5 * np.sin(2 * np.pi * t), 0.0, -2.0])


def open_loop(plant, steps=300, dt=1e-3):
    """Gravity held by the bare model's g(q0), plus 0.2 N·m sinusoids on every joint: the
    arm swings freely, so the joints' accelerations show their inertia directly."""
    g0 = ArmDynamics(load_arm_model(armature=0.0, tool_mass=PAYLOAD)).gravity(Q0)
    plant.reset(Q0)
    out = []
    for k in range(steps):
        tau = g0 + 0.2 * np.sin(2 * np.pi * np.array([1.0, 1.5, 2.0, 2.5, 3.0]) * k * dt)
        q, _ = plant.step(tau, dt)
        out.append(q)
    if hasattr(plant, "close"):
        plant.close()
    return np.array(out)


def test_pybullet_plant_moves_as_the_pinocchio_plant_with_armature():
    pin = open_loop(PinocchioPlant(armature=arm.ARMATURE, payload=PAYLOAD, viscous=0.05, coulomb=0.052,
                                   tool_force=tool_force))
    pyb = open_loop(PyBulletPlant(payload=PAYLOAD, viscous=0.05, coulomb=0.052, tool_force=tool_force))
    bare = open_loop(PyBulletPlant(armature=0.0, payload=PAYLOAD, viscous=0.05, coulomb=0.052,
                                   tool_force=tool_force))
    moved = np.abs(pin - Q0).max()
    # The two engines agree on M and h to ~1e-8 (test_pybullet.py); what is left is the
    # integrators. RK4 at 1 ms is converged here (1e-5 rad from RK4 at 0.1 ms); PyBullet's
    # semi-implicit Euler at 0.1 ms is first order: 1.5e-4 rad, and 10 times less at
    # 0.01 ms (measured), so 5e-4 rad bounds it with room.
    assert moved > 0.2
    np.testing.assert_allclose(pyb, pin, rtol=0, atol=5e-4)
    # Without the armature the light wrist swings an order of magnitude further.
    assert np.abs(bare - pin).max() > 0.2 * moved


def test_armature_must_be_non_negative():
    with pytest.raises(ValueError, match="armature"):
        PyBulletPlant(armature=-1.0)

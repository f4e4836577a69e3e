import numpy as np
import pytest

from eyehand.robot import model
from eyehand.robot.backends.base import BackendError
from eyehand.robot.backends.kinematic import KinematicArm


def test_moves_at_the_speed_limit_and_stops_at_the_target():
    with KinematicArm(max_speed=1.0) as arm:
        arm.command_joints([1.0, -0.5, 0, 0, 0])
        # after 0.25 s at 1 rad/s each joint has covered at most 0.25 rad
        np.testing.assert_allclose(arm.advance(0.25), [0.25, -0.25, 0, 0, 0])
        assert arm.time_to_target() == pytest.approx(0.75)
        arm.advance(10.0)
        np.testing.assert_allclose(arm.read_joints(), [1.0, -0.5, 0, 0, 0])


def test_targets_are_clamped_to_limits_and_gripper_too():
    with KinematicArm() as arm:
        sent = arm.command_joints([0, 0, 5.0, 0, 0])
        assert sent[2] == model.JOINT_LIMITS[2, 1]
        assert arm.close_gripper() == model.GRIPPER_LIMITS[0]
        assert arm.open_gripper() == model.GRIPPER_LIMITS[1]


def test_relaxed_arm_does_not_move_and_unconnected_arm_refuses():
    arm = KinematicArm()
    with pytest.raises(BackendError, match="not connected"):
        arm.read_joints()
    arm.connect()
    arm.command_joints([0.5, 0, 0, 0, 0])
    arm.relax()
    arm.advance(1.0)
    np.testing.assert_allclose(arm.read_joints(), 0)
    with pytest.raises(ValueError, match="max_speed"):
        arm.command_joints(np.zeros(5), max_speed=0)

"""The interface every arm backend speaks (kinematic sim, PyBullet, Firmata, Feetech).

Code above the driver (``eyehand arm move``, ``eyehand servo arm``, the tile-replacement
loop) talks only to this interface, in joint units (rad, rad/s), so it runs unchanged on
any backend. Each backend clamps commands to the joint, speed and torque limits itself.
"""

from __future__ import annotations

import abc

import numpy as np


class BackendError(RuntimeError):
    """A backend could not carry out a command; the message says which and why."""


class ArmBackend(abc.ABC):
    """One arm: five revolute joints plus a gripper.

    Joint vectors are ``(5,)`` float arrays in radians, ordered base yaw, shoulder pitch,
    elbow pitch, wrist pitch, wrist roll. The gripper is a scalar opening in radians.
    Use as a context manager: ``with make_backend(...) as arm: arm.move_to(q)``.
    """

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link and bring the arm to a known state (slowly, if it moves)."""

    @abc.abstractmethod
    def read_joints(self) -> np.ndarray:
        """Return the measured joint positions, ``(5,)`` rad."""

    @abc.abstractmethod
    def command_joints(self, q: np.ndarray, max_speed: float | None = None) -> np.ndarray:
        """Send a joint position target ``(5,)`` rad; return the target actually sent
        after clamping to joint limits. ``max_speed`` (rad/s) limits the motion toward it."""

    @abc.abstractmethod
    def set_gripper(self, opening: float) -> float:
        """Command the gripper opening in rad (clamped); return the value sent."""

    def open_gripper(self) -> float:
        return self.set_gripper(np.inf)

    def close_gripper(self) -> float:
        return self.set_gripper(-np.inf)

    @abc.abstractmethod
    def hold(self) -> None:
        """Keep the current position with torque on."""

    @abc.abstractmethod
    def relax(self) -> None:
        """Turn torque off (the arm may sag)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Leave the arm in a safe state and release the link."""

    def __enter__(self) -> "ArmBackend":
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

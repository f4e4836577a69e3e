"""The interface every arm backend speaks (kinematic sim, PyBullet, Firmata, Feetech).

Code above the driver (``eyehand arm move``, ``eyehand servo arm``, the tile-replacement
loop) talks only to this interface, in joint units (rad, rad/s), so it runs unchanged on
any backend. Each backend clamps commands to the joint, speed and torque limits itself.
"""

from __future__ import annotations

import abc

import numpy as np

from eyehand.robot import model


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


class ServoLinkBackend(ArmBackend):
    """What the backends driving real servos over a serial link (Firmata, Feetech) share:
    a fault latches in ``fault`` until the next ``connect()``, and Ctrl-C during a move
    leaves the servos in ``safe_state()``."""

    fault: str | None = None
    max_speed: float

    @abc.abstractmethod
    def safe_state(self):
        """Hold or relax the servos, as configured (best effort)."""

    def _checked_command(self, q: np.ndarray, max_speed: float | None) -> tuple[np.ndarray, float]:
        """The joint target checked against the model, and the speed to move at (rad/s)."""
        q = model.check_joints(q)
        speed = self.max_speed if max_speed is None else float(max_speed)
        if not speed > 0:
            raise ValueError(f"max_speed must be > 0 rad/s, got {max_speed}")
        return q, speed

    def _interrupted(self) -> None:
        """Call from ``except KeyboardInterrupt`` before re-raising."""
        self.fault = "interrupted (Ctrl-C)"
        self.safe_state()

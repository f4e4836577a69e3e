"""A kinematic arm: commanded positions are reached at a speed limit, no physics.

The fastest backend, for tests and for loops that only need the arm to go where it is told
(visual servoing on a rendered scene, the tile-replacement planner). Time is simulated by
default — call :meth:`KinematicArm.advance` — or taken from the wall clock with
``realtime=True``, so a loop written for real servos runs unchanged.
"""

from __future__ import annotations

import time

import numpy as np

from eyehand.robot import model
from eyehand.robot.backends.base import ArmBackend, BackendError


class KinematicArm(ArmBackend):
    """Joint positions that move toward their targets at no more than the speed limit.

    Parameters
    ----------
    q0 : (5,) array_like, optional
        Starting joint positions (rad); zeros (arm straight up) by default.
    max_speed : float or (5,) array_like, optional
        Default speed limit (rad/s); the servo limits of :data:`model.VELOCITY_LIMITS`.
    realtime : bool
        If True, :meth:`read_joints` first advances by the wall-clock time since the last
        update; otherwise time moves only through :meth:`advance`.
    """

    def __init__(self, q0=None, max_speed=None, realtime: bool = False):
        self._q = model.clamp_joints(np.zeros(5) if q0 is None else model.check_joints(q0, "q0"))
        self._target = self._q.copy()
        self._default_speed = np.broadcast_to(
            model.VELOCITY_LIMITS if max_speed is None else np.asarray(max_speed, float), (5,)
        ).copy()
        self._speed = self._default_speed.copy()
        self._gripper = 0.0
        self._gripper_target = 0.0
        self._realtime = realtime
        self._stamp = time.monotonic()
        self._connected = False
        self._torque_on = True
        self.time = 0.0

    def connect(self) -> None:
        self._connected = True
        self._stamp = time.monotonic()

    def _require(self) -> None:
        if not self._connected:
            raise BackendError("kinematic arm: not connected (call connect() or use `with`)")

    def advance(self, dt: float) -> np.ndarray:
        """Move every joint toward its target for ``dt`` seconds; return the new positions."""
        if dt < 0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        self.time += dt
        if self._torque_on:
            step = np.clip(self._target - self._q, -self._speed * dt, self._speed * dt)
            self._q = self._q + step
            g_step = model.GRIPPER_VELOCITY_LIMIT * dt
            self._gripper += float(np.clip(self._gripper_target - self._gripper, -g_step, g_step))
        return self._q.copy()

    def time_to_target(self) -> float:
        """Seconds until every joint reaches its target at the current speed limits."""
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(self._speed > 0, np.abs(self._target - self._q) / self._speed, np.inf)
        t = np.where(self._target == self._q, 0.0, t)
        g = abs(self._gripper_target - self._gripper) / model.GRIPPER_VELOCITY_LIMIT
        return float(max(t.max(), g))

    def settle(self) -> float:
        """Advance until every target is reached; return the simulated time that took."""
        dt = self.time_to_target()
        if np.isfinite(dt):
            self.advance(dt)
            self._q = self._target.copy() if self._torque_on else self._q
        return dt

    def read_joints(self) -> np.ndarray:
        self._require()
        if self._realtime:
            now = time.monotonic()
            self.advance(now - self._stamp)
            self._stamp = now
        return self._q.copy()

    def read_gripper(self) -> float:
        """Current gripper opening (rad)."""
        return self._gripper

    def command_joints(self, q: np.ndarray, max_speed: float | None = None) -> np.ndarray:
        self._require()
        if self._realtime:
            self.read_joints()
        target = model.clamp_joints(model.check_joints(q))
        self._target = target
        if max_speed is None:
            self._speed = self._default_speed.copy()
        else:
            if not max_speed > 0:
                raise ValueError(f"max_speed must be > 0 rad/s, got {max_speed}")
            self._speed = np.minimum(self._default_speed, float(max_speed))
        return target.copy()

    def set_gripper(self, opening: float) -> float:
        self._require()
        lo, hi = model.GRIPPER_LIMITS
        self._gripper_target = float(np.clip(opening, lo, hi))
        return self._gripper_target

    def hold(self) -> None:
        self._require()
        self._torque_on = True
        self._target = self._q.copy()

    def relax(self) -> None:
        self._require()
        self._torque_on = False

    def close(self) -> None:
        self._connected = False

"""Forward kinematics, frame Jacobians, singularity measures and numerical IK (Pinocchio).

:class:`ArmKinematics` wraps a Pinocchio model of the arm (or any URDF) and its data.
Poses are ``base_T_<frame>`` 4×4 arrays; Jacobians map ``q̇`` to the twist
``[v, ω]`` expressed in the base frame at the frame's origin (``LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from eyehand.robot import model as arm
from eyehand.robot.pinmodel import load_arm_model


@dataclass(frozen=True)
class Singularity:
    """Singularity measures of the 5-row task Jacobian at one configuration."""

    sigma_min: float
    sqrt_det_jjt: float
    near_singular: bool

    def to_dict(self) -> dict:
        return {"sigma_min": self.sigma_min, "sqrt_det_jjt": self.sqrt_det_jjt,
                "near_singular": self.near_singular}


@dataclass(frozen=True)
class NumericIKResult:
    """Outcome of :meth:`ArmKinematics.solve_ik`."""

    q: np.ndarray
    success: bool
    position_error: float
    rotation_error: float
    iterations: int
    restarts: int

    def to_dict(self) -> dict:
        return {"q": self.q.tolist(), "success": self.success,
                "position_error_m": self.position_error, "rotation_error_rad": self.rotation_error,
                "iterations": self.iterations, "restarts": self.restarts}


class ArmKinematics:
    """Kinematics of a Pinocchio model, by default the 5-joint arm with the gripper locked.

    Parameters
    ----------
    pin_model : pinocchio.Model, optional
        Any fixed-base model with joint limits; :func:`load_arm_model` () when None.
    tool_frame : str
        Name of the frame IK and the task Jacobian refer to.
    """

    def __init__(self, pin_model: pin.Model | None = None, tool_frame: str = arm.TOOL_FRAME):
        self.model = load_arm_model() if pin_model is None else pin_model
        self.data = self.model.createData()
        if not self.model.existFrame(tool_frame):
            raise ValueError(f"tool_frame {tool_frame!r} is not a frame of the model")
        self.tool_id = self.model.getFrameId(tool_frame)
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()

    @property
    def nq(self) -> int:
        return self.model.nq

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be a finite ({self.model.nq},) vector, got shape {q.shape}")
        return q

    def frame_id(self, frame: str | int | None) -> int:
        if frame is None:
            return self.tool_id
        if isinstance(frame, str):
            if not self.model.existFrame(frame):
                raise ValueError(f"frame {frame!r} is not a frame of the model")
            return self.model.getFrameId(frame)
        return int(frame)

    def pose(self, q, frame: str | int | None = None) -> np.ndarray:
        """``base_T_frame`` (4×4) at ``q``; the tool frame by default."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[self.frame_id(frame)].homogeneous.copy()

    def jacobian(self, q, frame: str | int | None = None, local: bool = False) -> np.ndarray:
        """Frame Jacobian ``(6, nv)``: base-aligned at the frame origin, or in the frame itself
        with ``local=True``."""
        ref = pin.LOCAL if local else pin.LOCAL_WORLD_ALIGNED
        return pin.computeFrameJacobian(self.model, self.data, self._q(q), self.frame_id(frame),
                                        ref).copy()

    def task_jacobian(self, q) -> np.ndarray:
        """The 5-row task Jacobian ``(5, nv)``: tool linear velocity (m/s, base frame), then
        angular velocity about the pitch axis and about the tool's approach axis (rad/s).

        These are the five motions a yaw–pitch–pitch–pitch–roll arm can make; rows mix
        m/s and rad/s, so σ values carry the arm's length scale (≈ 0.3 m).
        """
        jac = self.jacobian(q)
        base_T_tool = self.data.oMf[self.tool_id].homogeneous
        approach = base_T_tool[:3, 2]
        p = base_T_tool[:3, 3]
        # The pitch axis is horizontal and normal to the arm's plane (base z, approach).
        pitch_axis = np.cross(approach, [0.0, 0.0, 1.0])
        if np.linalg.norm(pitch_axis) < 1e-9:
            pitch_axis = np.cross([0.0, 0.0, 1.0], [p[0], p[1], 0.0])
        if np.linalg.norm(pitch_axis) < 1e-9:
            pitch_axis = base_T_tool[:3, 1]
        pitch_axis = pitch_axis / np.linalg.norm(pitch_axis)
        return np.vstack([jac[:3], pitch_axis @ jac[3:], approach @ jac[3:]])

    def singularity(self, q, threshold: float = 1e-3) -> Singularity:
        """σ_min and √det(J Jᵀ) of :meth:`task_jacobian`; ``near_singular`` when σ_min < threshold."""
        jac = self.task_jacobian(q)
        sigma = np.linalg.svd(jac, compute_uv=False)
        return Singularity(float(sigma[-1]), float(np.prod(sigma)), bool(sigma[-1] < threshold))

    def random_configuration(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform random joint vector(s) within the limits."""
        size = (self.nq,) if n is None else (n, self.nq)
        return rng.uniform(self.lower, self.upper, size=size)

    def solve_ik(self, target_T: np.ndarray, q0=None, weights=None, tol: float = 1e-10,
                 max_iter: int = 100, damping: float = 1e-6, restarts: int = 50, stall_iter: int = 10,
                 rng: np.random.Generator | None = None) -> NumericIKResult:
        """Damped-least-squares Newton–Raphson IK for the tool frame, inside joint limits.

        Iterates ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ W e`` with ``e = log6(base_T_tool⁻¹ target)`` (in
        the tool frame) and ``λ² = damping + ½‖W e‖²`` — the Levenberg–Marquardt-style
        damping shrinks near the solution, so convergence turns quadratic there — and
        clips ``q`` to the limits after each step. If it stalls, it restarts from a random
        configuration, up to ``restarts`` times.

        Parameters
        ----------
        target_T : (4, 4) ndarray
            ``base_T_tool`` to reach.
        q0 : (nq,) array_like, optional
            Start; the middle of the joint ranges by default.
        weights : (6,) array_like, optional
            Weights of the error rows ``[v, ω]``; zero a row to leave it free (a 5-DOF arm
            given a pose it cannot take fully).
        tol : float
            Convergence threshold on ``‖W e‖`` (m and rad).
        restarts, stall_iter : int
            Random restarts allowed, and iterations without 0.1 % progress that end a try.
        """
        target = pin.SE3(np.asarray(target_T, dtype=float))
        w = np.ones(6) if weights is None else np.asarray(weights, dtype=float)
        rng = np.random.default_rng(0) if rng is None else rng
        q = 0.5 * (self.lower + self.upper) if q0 is None else np.clip(self._q(q0), self.lower, self.upper)
        total = 0
        for attempt in range(restarts + 1):
            if attempt:
                q = self.random_configuration(rng)
            best, since_best = np.inf, 0
            for _ in range(max_iter):
                total += 1
                pin.framesForwardKinematics(self.model, self.data, q)
                err = pin.log6(self.data.oMf[self.tool_id].actInv(target)).vector * w
                norm = float(np.linalg.norm(err))
                if norm < tol:
                    return self._result(q, target, True, total, attempt)
                if norm < 0.999 * best:
                    best, since_best = norm, 0
                else:
                    since_best += 1
                    if since_best >= stall_iter:
                        break  # stuck (usually against a limit): restart elsewhere
                jac = pin.computeFrameJacobian(self.model, self.data, q, self.tool_id, pin.LOCAL)
                jac = pin.Jlog6(self.data.oMf[self.tool_id].actInv(target)) @ jac * w[:, None]
                dq = self._limited_step(q, jac, err, damping + 0.5 * norm * norm)
                q = np.clip(pin.integrate(self.model, q, dq), self.lower, self.upper)
        return self._result(q, target, False, total, restarts)

    def _limited_step(self, q, jac, err, lam2) -> np.ndarray:
        """DLS step that frees the joints sitting on a limit and pushing past it, so the
        others can still move the tool (a one-pass active set)."""
        free = np.ones(len(q), dtype=bool)
        for _ in range(2):
            j = jac * free
            dq = j.T @ np.linalg.solve(j @ j.T + lam2 * np.eye(len(err)), err)
            pushing = ((q <= self.lower) & (dq < 0)) | ((q >= self.upper) & (dq > 0))
            if not np.any(pushing & free):
                break
            free &= ~pushing
        return dq

    def _result(self, q, target, success, iterations, restarts) -> NumericIKResult:
        pin.framesForwardKinematics(self.model, self.data, q)
        current = self.data.oMf[self.tool_id]
        pos = float(np.linalg.norm(current.translation - target.translation))
        rot = float(np.linalg.norm(pin.log3(current.rotation.T @ target.rotation)))
        return NumericIKResult(q.copy(), success, pos, rot, iterations, restarts)

"""Rigid-body dynamics of the arm from Pinocchio: ``M(q) q̈ + C(q, q̇) q̇ + g(q) = τ``.

The armature (rotor inertia reflected at each joint) is part of ``M`` when the model has it
(``load_arm_model(armature=...)``): Pinocchio's ``crba`` and ``rnea`` both add it. The
thesis derives the same equations by Lagrange–Euler; Pinocchio evaluates them with the
recursive Newton–Euler (``rnea``) and composite-rigid-body (``crba``) algorithms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from eyehand.robot import model as arm
from eyehand.robot.pinmodel import load_arm_model


class ArmDynamics:
    """Dynamics terms of a Pinocchio model (the 5-joint arm by default)."""

    def __init__(self, pin_model: pin.Model | None = None):
        self.model = load_arm_model(armature=arm.ARMATURE) if pin_model is None else pin_model
        self.data = self.model.createData()

    def mass_matrix(self, q) -> np.ndarray:
        """``M(q)`` ``(nv, nv)``, symmetric (``crba`` fills the upper triangle only)."""
        upper = pin.crba(self.model, self.data, np.asarray(q, float))
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """``C(q, q̇)`` ``(nv, nv)`` with ``Ṁ − 2C`` skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, float),
                                         np.asarray(v, float)).copy()

    def gravity(self, q) -> np.ndarray:
        """``g(q)`` ``(nv,)`` (N·m)."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)).copy()

    def nonlinear(self, q, v) -> np.ndarray:
        """``C(q, q̇) q̇ + g(q)`` ``(nv,)``."""
        return pin.nonLinearEffects(self.model, self.data, np.asarray(q, float),
                                    np.asarray(v, float)).copy()

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """``τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`` ``(nv,)`` (``rnea``)."""
        return pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(v, float),
                        np.asarray(a, float)).copy()

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """``q̈ = M⁻¹ (τ − C q̇ − g)`` (``aba``)."""
        return pin.aba(self.model, self.data, np.asarray(q, float), np.asarray(v, float),
                       np.asarray(tau, float)).copy()

    def torques_along(self, q, v, a) -> np.ndarray:
        """Inverse dynamics along a sampled trajectory: ``(N, nv)`` from ``(N, nv)`` inputs."""
        return np.array([self.inverse_dynamics(*row) for row in zip(q, v, a)])


@dataclass(frozen=True)
class TorqueBudget:
    """Peak and RMS torque of each joint along a trajectory against its servo limit."""

    joint_names: tuple[str, ...]
    peak: np.ndarray
    rms: np.ndarray
    limit: np.ndarray

    @property
    def within_limits(self) -> bool:
        return bool(np.all(self.peak <= self.limit))

    @property
    def most_loaded(self) -> str:
        return self.joint_names[int(np.argmax(self.peak / self.limit))]

    def to_dict(self) -> dict:
        return {
            "joints": {n: {"peak_Nm": float(p), "rms_Nm": float(r), "limit_Nm": float(lim),
                           "peak_over_limit": float(p / lim)}
                       for n, p, r, lim in zip(self.joint_names, self.peak, self.rms, self.limit)},
            "within_limits": self.within_limits,
            "most_loaded": self.most_loaded,
        }


def torque_budget(tau: np.ndarray, limits=arm.TORQUE_LIMITS,
                  names=arm.JOINT_NAMES) -> TorqueBudget:
    """Summarise ``(N, 5)`` joint torques against the servo limits."""
    tau = np.asarray(tau, float)
    return TorqueBudget(tuple(names), np.abs(tau).max(axis=0), np.sqrt(np.mean(tau**2, axis=0)),
                        np.asarray(limits, float))

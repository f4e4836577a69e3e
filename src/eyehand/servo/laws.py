"""Control laws: IBVS, the two classical PBVS laws, adaptive gain, twist saturation.

Every law returns the camera twist ``v_c = [vx, vy, vz, wx, wy, wz]`` (m/s, rad/s, camera
frame) that makes the task error decay as ``de/dt = -λ e``.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches",
IEEE Robotics & Automation Magazine 13(4), 2006. doi:10.1109/MRA.2006.250573
ViSP 3.x, ``modules/vs/src/vpAdaptiveGain.cpp`` (λ(x) = (λ0 − λ∞) exp(−λ'0 x / (λ0 − λ∞)) + λ∞),
``modules/vs/src/vpServo.cpp`` (``vpServo::computeControlLaw``: ``e1 = J1p * error;
e = -lambda(e1) * e1;``) and ``modules/robot/src/vpRobot.cpp`` (``vpRobot::saturateVelocities``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import lapack

from eyehand.servo.se3 import theta_u_from_matrix

PBVS_LAWS = ("cd_T_c", "c_T_o")

# Singular values below this fraction of the largest are treated as zero by `pinv_apply`.
PINV_RCOND = 1e-6


def pinv_apply(J, e) -> np.ndarray:
    """``J⁺ e`` for a tall or square ``J`` ``(m, n)``: the Moore–Penrose pseudo-inverse applied.

    Singular values below ``PINV_RCOND · σ_max`` count as zero, so rank-deficient
    matrices (the mean interaction matrix at a 180° rotation about the optical axis)
    give the minimum-norm solution.

    Notes
    -----
    The usual full-rank case solves the normal equations ``JᵀJ x = Jᵀe`` by Cholesky
    (LAPACK ``dposv``, called directly: for the 8×6 matrix of four points this is ten
    times cheaper than ``numpy.linalg.pinv``). The Cholesky factor's diagonal is the R
    of a QR of ``J`` up to signs; when its smallest entry falls below ``PINV_RCOND``
    times its largest, or the factorisation fails, the truncated eigen-decomposition of
    ``JᵀJ`` (``dsyev``) gives the pseudo-inverse instead.
    """
    J = np.asarray(J, dtype=float)
    A = J.T @ J
    b = J.T @ e
    c, x, info = lapack.dposv(A, b)
    if info == 0:
        d = c.diagonal()
        if d.min() > PINV_RCOND * d.max():
            return x
    lam, V, info = lapack.dsyev(A)
    if info != 0:
        raise np.linalg.LinAlgError("eigen-decomposition of JᵀJ did not converge")
    keep = lam > (PINV_RCOND**2) * lam[-1]
    Vk = V[:, keep]
    return Vk @ ((b @ Vk) / lam[keep])


@dataclass(frozen=True)
class AdaptiveGain:
    """A gain that is high near convergence and low far from it (ViSP's ``vpAdaptiveGain``).

    ``λ(x) = (λ0 − λ∞) exp(−λ'0 x / (λ0 − λ∞)) + λ∞``. ViSP's ``vpServo::computeControlLaw``
    evaluates it on ``x = ‖e1‖∞`` with ``e1 = L̂⁺ e``, the velocity *before* the gain
    (``e1 = J1p * error; e = -lambda(e1) * e1;``), not on the task error itself: every law
    here passes that unit-gain velocity to :func:`apply_gain`.

    Parameters
    ----------
    gain_at_zero : float
        λ0, the gain when the error is zero (1/s).
    gain_at_infinity : float
        λ∞, the gain for very large errors (1/s).
    slope_at_zero : float
        λ'0, the slope of λ(x) at x = 0.
    """

    gain_at_zero: float
    gain_at_infinity: float
    slope_at_zero: float

    def __post_init__(self):
        if not (self.gain_at_zero > 0 and self.gain_at_infinity > 0):
            raise ValueError(
                f"adaptive gain: λ0 and λ∞ must be positive, got {self.gain_at_zero}, {self.gain_at_infinity}"
            )
        if self.slope_at_zero < 0:
            raise ValueError(f"adaptive gain: slope at zero must be >= 0, got {self.slope_at_zero}")

    def value(self, x: float) -> float:
        """λ(x) for a scalar ``x >= 0`` (``vpAdaptiveGain::value``)."""
        a = self.gain_at_zero - self.gain_at_infinity
        # vpAdaptiveGain::initStandard sets the exponent's coefficient to 0 when λ0 = λ∞.
        if abs(a) <= np.finfo(float).eps:
            return self.gain_at_infinity
        return a * math.exp(-self.slope_at_zero / a * x) + self.gain_at_infinity

    def __call__(self, v) -> float:
        """λ(‖v‖∞) for a vector ``v`` (``vpAdaptiveGain::operator()(const vpColVector &)``)."""
        return self.value(float(np.max(np.abs(v))) if np.size(v) else 0.0)

    def to_dict(self) -> dict:
        return asdict(self)


def gain_value(gain, v) -> float:
    """λ for the unit-gain velocity ``v``: ``gain`` itself if a number, ``gain(v)`` if adaptive."""
    return float(gain(v)) if callable(gain) else float(gain)


def apply_gain(gain, v: np.ndarray) -> np.ndarray:
    """``−λ(v) v`` for the unit-gain velocity ``v = L̂⁺ e``, an ndarray (ViSP:
    ``e = -lambda(e1) * e1``)."""
    return v * -(gain(v) if callable(gain) else float(gain))


def saturate_velocities(v, v_max) -> np.ndarray:
    """Scale the whole vector ``v`` by the largest per-axis excess ``|v_i| / v_max_i``.

    ViSP's ``vpRobot::saturateVelocities``: ``scale = min over axes with |v_i| > |v_max_i|
    of |v_max_i| / |v_i|``, then ``v * scale``. One factor for all axes keeps the direction
    of motion (the task error still decays along the same path, only more slowly);
    clipping axes one by one would bend the path. ``v_max`` broadcasts against ``v``;
    ``inf`` leaves an axis free.
    """
    v = np.asarray(v, dtype=float)
    limit = np.abs(np.broadcast_to(np.asarray(v_max, dtype=float), v.shape))
    a = np.abs(v)
    over = a > limit
    if not over.any():
        return v.copy()
    return v * float(np.min(limit[over] / a[over]))


def saturate_twist(v, max_linear: float | None = None, max_angular: float | None = None) -> np.ndarray:
    """Saturate a twist ``[vx, vy, vz, wx, wy, wz]`` as ViSP's simulated robots do.

    ``max_linear`` (m/s) bounds each of ``|vx|, |vy|, |vz|`` and ``max_angular`` (rad/s)
    each of ``|wx|, |wy|, |wz|`` (``vpSimulatorCamera::setVelocity`` fills ``v_max`` with
    ``getMaxTranslationVelocity()`` and ``getMaxRotationVelocity()``); the whole twist is
    then scaled by :func:`saturate_velocities`. ``None`` leaves that part free.
    """
    lin = math.inf if max_linear is None else float(max_linear)
    ang = math.inf if max_angular is None else float(max_angular)
    return saturate_velocities(v, [lin, lin, lin, ang, ang, ang])


def ibvs_velocity(L_hat, e, gain) -> np.ndarray:
    """IBVS camera twist ``v_c = −λ L̂⁺ e`` with ``e = s − s*``; an adaptive λ is evaluated
    on ``‖L̂⁺ e‖∞`` as in ViSP."""
    return apply_gain(gain, pinv_apply(L_hat, e))


def _pbvs_parts(c_T_o, cd_T_o):
    """``c*_R_c``, ``c*t_c`` and θu of ``c*_R_c`` with 3×3 algebra only."""
    R = cd_T_o[:3, :3] @ c_T_o[:3, :3].T
    t = cd_T_o[:3, 3] - R @ c_T_o[:3, 3]
    return R, t, theta_u_from_matrix(R)


def pbvs_error(c_T_o, cd_T_o, law: str = "cd_T_c") -> np.ndarray:
    """PBVS task error ``(6,)``: translation then θu.

    ``cd_T_c`` law: ``e = (c*t_c, θu)`` from the pose of the current camera in the desired
    camera frame, ``c*_T_c = c*_T_o · (c_T_o)⁻¹``. ``c_T_o`` law: ``e = (ct_o − c*t_o, θu)``,
    with the same θu of ``c*_R_c``.
    """
    c_T_o = np.asarray(c_T_o, dtype=float)
    cd_T_o = np.asarray(cd_T_o, dtype=float)
    _, t, tu = _pbvs_parts(c_T_o, cd_T_o)
    if law == "cd_T_c":
        return np.concatenate([t, tu])
    if law == "c_T_o":
        return np.concatenate([c_T_o[:3, 3] - cd_T_o[:3, 3], tu])
    raise ValueError(f"PBVS law must be one of {PBVS_LAWS}, got {law!r}")


def pbvs_velocity(c_T_o, cd_T_o, gain, law: str = "cd_T_c") -> tuple[np.ndarray, np.ndarray]:
    """PBVS camera twist and task error.

    ``cd_T_c``: ``v = −λ Rᵀ c*t_c``, ``ω = −λ θu`` (R = c*_R_c): the camera centre moves
    on a straight line in 3-D. ``c_T_o``: ``v = −λ ((c*t_o − ct_o) + [ct_o]× θu)``,
    ``ω = −λ θu``: the target origin moves on a straight line in the image.

    Returns
    -------
    v_c : (6,) camera twist
    e : (6,) task error, as :func:`pbvs_error`
    """
    c_T_o = np.asarray(c_T_o, dtype=float)
    cd_T_o = np.asarray(cd_T_o, dtype=float)
    R, t, tu = _pbvs_parts(c_T_o, cd_T_o)
    if law == "cd_T_c":
        e = np.concatenate([t, tu])
        v = t @ R  # Rᵀ t
    elif law == "c_T_o":
        to = c_T_o[:3, 3]
        e = np.concatenate([to - cd_T_o[:3, 3], tu])
        v = np.cross(to, tu) - e[:3]
    else:
        raise ValueError(f"PBVS law must be one of {PBVS_LAWS}, got {law!r}")
    # The closed form is L⁺e for the 6-D pose feature; an adaptive λ is evaluated on it.
    return apply_gain(gain, np.concatenate([v, tu])), e

"""Control design on the linearised joint model, with python-control.

The linear model drops Coulomb friction (as the report did): θ/τ = 1 / (J s² + F_v s),
discretised with a zero-order hold at the 1 ms control period. Three designs:

* root locus / pole placement in the z-plane: a lead compensator K (z − a)/(z − p) with K and
  p placing a closed-loop pair at the report's ζ ≈ 0.7, ω_n ≈ 62.8 rad/s (the gain is
  checked to lie on the root locus);
* PID in parallel form, by pole placement of the third-order loop
  J (s + αω)(s² + 2ζω s + ω²);
* discrete LQR on the model augmented with the integral of the position error.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from eyehand.juggle.controllers import LeadGains, PIDGains, StateFeedbackGains


def linear_model(J: float, F_v: float) -> ct.TransferFunction:
    """θ(s)/τ(s) = 1 / (J s² + F_v s)."""
    if not (J > 0 and F_v >= 0):
        raise ValueError(f"need J > 0 and F_v >= 0, got J={J}, F_v={F_v}")
    return ct.tf([1.0], [J, F_v, 0.0])


def discrete_model(J: float, F_v: float, dt: float = 1e-3) -> ct.TransferFunction:
    """ZOH discretisation of :func:`linear_model`."""
    return ct.sample_system(linear_model(J, F_v), dt, method="zoh")


def desired_z_poles(zeta: float, wn: float, dt: float) -> np.ndarray:
    """The z-plane image exp(s dt) of the continuous pair with damping ζ, frequency ω_n."""
    s = -zeta * wn + 1j * wn * np.sqrt(1.0 - zeta**2)
    return np.exp(np.array([s, np.conj(s)]) * dt)


@dataclass(frozen=True)
class RootLocusDesign:
    gains: LeadGains
    closed_loop_poles: np.ndarray
    desired_poles: np.ndarray
    locus_gain_error: float

    def to_dict(self) -> dict:
        return {"gains": self.gains.to_dict(),
                "closed_loop_poles": [[p.real, p.imag] for p in self.closed_loop_poles],
                "desired_poles": [[p.real, p.imag] for p in self.desired_poles],
                "locus_gain_error": self.locus_gain_error}


def design_root_locus(J: float, F_v: float, dt: float = 1e-3, zeta: float = 0.7,
                      wn: float = 62.8, zero: float | None = None) -> RootLocusDesign:
    """Lead compensator K (z − a)/(z − p) with a closed-loop pair at (ζ, ω_n).

    The zero ``a`` defaults to exp(−ζ ω_n dt / 2), a lead zero below the desired pair (as
    rltool's users place it); K and p then follow from requiring the desired pole z_d to be
    a root of (z − 1)(z − a_p)(z − p) + K N(z)(z − a), which is linear in (K, p). The gain is
    checked against python-control's root locus at that K.
    """
    G = discrete_model(J, F_v, dt)
    num = np.atleast_1d(np.squeeze(G.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(G.den[0][0])).astype(float)
    a = float(np.exp(-zeta * wn * dt / 2.0)) if zero is None else float(zero)
    zd = desired_z_poles(zeta, wn, dt)
    z = zd[0]
    D = np.polyval(den, z)        # (z − 1)(z − a_p)
    N = np.polyval(num, z) * (z - a)
    # D (z − p) + K N = 0  →  −D p + N K = −D z, split into real and imaginary parts
    M = np.array([[(-D).real, N.real], [(-D).imag, N.imag]])
    p, K = np.linalg.solve(M, np.array([(-D * z).real, (-D * z).imag]))
    L0 = ct.tf([1.0, -a], [1.0, -p], dt) * G
    rl = ct.root_locus_map(L0, [K])
    poles = np.sort_complex(rl.loci[0])
    err = float(np.min(np.abs(poles - zd[0])))
    return RootLocusDesign(LeadGains(float(K), a, float(p)), poles, zd, err)


def design_pid(J: float, F_v: float, wn: float = 70.0, zeta: float = 1.0, alpha: float = 1.0,
               Tf: float = 1.5e-3, b: float = 0.0, Tt: float = 0.01) -> PIDGains:
    """PID gains placing J s³ + (F_v + Kd) s² + Kp s + Ki at J (s + αω)(s² + 2ζω s + ω²)."""
    w = wn
    Kd = J * (2.0 * zeta * w + alpha * w) - F_v
    Kp = J * (w * w + 2.0 * zeta * alpha * w * w)
    Ki = J * alpha * w**3
    return PIDGains(float(Kp), float(Ki), float(Kd), Tf, b, Tt)


def pid_closed_loop(J: float, F_v: float, g: PIDGains) -> ct.TransferFunction:
    """Continuous closed loop θ/r of the 2-DOF PID (P weight b, D on measurement)."""
    P = linear_model(J, F_v)
    s = ct.tf("s")
    C_fb = g.Kp + g.Ki / s + g.Kd * s / (g.Tf * s + 1)
    C_ff = g.b * g.Kp + g.Ki / s
    return ct.minreal(C_ff * P / (1 + C_fb * P), verbose=False)


def augmented_model(J: float, F_v: float, dt: float = 1e-3):
    """Discrete (A, B) for the state [∫e, e, ω] with e = θ − r (r constant)."""
    sysd = ct.sample_system(ct.ss([[0, 1], [0, -F_v / J]], [[0], [1 / J]], [[1, 0]], [[0]]), dt)
    A = np.zeros((3, 3))
    A[0, 0], A[0, 1] = 1.0, dt
    A[1:, 1:] = sysd.A
    B = np.zeros((3, 1))
    B[1:, :] = sysd.B
    return A, B


def design_lqr(J: float, F_v: float, dt: float = 1e-3, q_int: float = 2.0e3, q_pos: float = 4.0e3,
               q_vel: float = 1.0, r: float = 1.0, Tt: float = 0.01) -> tuple[StateFeedbackGains, np.ndarray]:
    """Discrete LQR on :func:`augmented_model`; returns the gains and closed-loop eigenvalues."""
    A, B = augmented_model(J, F_v, dt)
    K, _, E = ct.dlqr(A, B, np.diag([q_int, q_pos, q_vel]), np.array([[r]]))
    K = np.asarray(K).ravel()
    return StateFeedbackGains(float(K[0]), float(K[1]), float(K[2]), Tt), np.asarray(E)

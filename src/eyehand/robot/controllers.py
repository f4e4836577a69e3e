"""Joint-space tracking controllers: PD + gravity, computed torque, PD + sliding mode, and a
disturbance observer that wraps either of the last two.

Every controller is called as ``tau = ctrl(t, q, v, q_d, v_d, a_d)`` once per control
period, with the measured state and the reference, and returns the torque it applies,
clipped to the servo limit (so a wrapping observer knows what was applied). All use the
same gains ``Kp``, ``Kd`` (default 100 s⁻², 20 s⁻¹: ω_n = 10 rad/s, ζ = 1), as an
acceleration law scaled by the nominal inertia, so every controller aims at the same
error dynamics ``ë + Kd ė + Kp e = 0``. The nominal model knows the arm and its armature,
not the payload, friction or external forces.

References
----------
J.-J. E. Slotine, W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991, ch. 7 (sliding
control, boundary layer). W.-H. Chen, D. J. Ballance, P. J. Gawthrop, J. O'Reilly, "A
nonlinear disturbance observer for robotic manipulators", IEEE Trans. Ind. Electron. 47(4),
2000, doi:10.1109/41.857974.
"""

from __future__ import annotations

import numpy as np

from eyehand.robot import model as arm
from eyehand.robot.dynamics import ArmDynamics

DEFAULT_KP = 100.0
DEFAULT_KD = 20.0


class Controller:
    """Base: holds the nominal dynamics, gains and torque limit."""

    name = "controller"

    def __init__(self, nominal: ArmDynamics | None = None, kp: float = DEFAULT_KP,
                 kd: float = DEFAULT_KD, torque_limit=arm.TORQUE_LIMITS):
        self.nominal = ArmDynamics() if nominal is None else nominal
        self.kp, self.kd = float(kp), float(kd)
        self.torque_limit = np.asarray(torque_limit, float)

    def reset(self) -> None:
        """Forget any internal state (observers, filters)."""

    def command(self, t, q, v, q_d, v_d, a_d) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, t, q, v, q_d, v_d, a_d) -> np.ndarray:
        return np.clip(self.command(t, q, v, q_d, v_d, a_d), -self.torque_limit, self.torque_limit)


class PDGravity(Controller):
    """``τ = D(q) (Kp e + Kd ė) + ĝ(q)``, ``e = q_d − q``, ``D = diag M̂(q)``.

    No feed-forward of the reference acceleration: it lags a moving reference.
    """

    name = "pd"

    def command(self, t, q, v, q_d, v_d, a_d):
        diag = np.diag(self.nominal.mass_matrix(q))
        return diag * (self.kp * (q_d - q) + self.kd * (v_d - v)) + self.nominal.gravity(q)


class ComputedTorque(Controller):
    """``τ = M̂(q) (q̈_d + Kd ė + Kp e) + Ĉ(q, q̇) q̇ + ĝ(q)`` (feedback linearisation)."""

    name = "ctc"

    def command(self, t, q, v, q_d, v_d, a_d):
        acc = a_d + self.kd * (v_d - v) + self.kp * (q_d - q)
        return self.nominal.mass_matrix(q) @ acc + self.nominal.nonlinear(q, v)


class PDSlidingMode(Controller):
    """PD + sliding-mode control (the thesis's PD-SMC, ``τ = Kp e + Kv ė + H sign(s)``).

    Sliding surface ``s = ė + λ e`` with ``λ = Kp / Kd`` (``e = q_d − q``). The law is

    ``τ = M̂(q) (q̈_d + Kd ė + Kp e) + Ĉ q̇ + ĝ + H ⊙ sat(s / φ)``

    — the PD part on the nominal model plus a switching term of gain ``H`` (N·m per joint).
    With ``boundary = 0`` it is ``H sign(s)`` (the ideal law, which chatters at the control
    rate); with ``boundary = φ > 0`` the sign is replaced by a saturation inside a boundary
    layer of width φ (rad/s), which trades a residual error ``|s| ≤ φ`` for a smooth torque.
    With ``V = ½ sᵀ M s``, ``V̇ ≤ −sᵀ (H sign(s) − d) < 0`` for any disturbance
    ``|d_i| < H_i``, so ``s → 0`` in finite time and then ``e → 0`` exponentially (rate λ).
    """

    name = "smc"

    def __init__(self, nominal=None, kp=DEFAULT_KP, kd=DEFAULT_KD, torque_limit=arm.TORQUE_LIMITS,
                 gain=0.4, boundary: float = 0.05):
        super().__init__(nominal, kp, kd, torque_limit)
        self.gain = np.broadcast_to(np.asarray(gain, float), (len(self.torque_limit),))
        if boundary < 0:
            raise ValueError(f"boundary must be >= 0 rad/s, got {boundary}")
        self.boundary = float(boundary)

    def switching(self, s: np.ndarray) -> np.ndarray:
        if self.boundary == 0:
            return np.sign(s)
        return np.clip(s / self.boundary, -1.0, 1.0)

    def command(self, t, q, v, q_d, v_d, a_d):
        e, de = q_d - q, v_d - v
        s = de + (self.kp / self.kd) * e
        acc = a_d + self.kd * de + self.kp * e
        return (self.nominal.mass_matrix(q) @ acc + self.nominal.nonlinear(q, v)
                + self.gain * self.switching(s))


class DisturbanceObserver(Controller):
    """Wrap a controller with a disturbance observer: ``τ = τ_inner − d̂``.

    The plant is modelled as ``M̂ q̈ + Ĉ q̇ + ĝ = τ + d``, with ``d`` everything the
    nominal model misses (payload, friction, tool forces). Each period the observer forms
    ``d_k = M̂ (q̇_k − q̇_{k−1}) / Δt + Ĉ q̇ + ĝ − τ_{k−1}`` from the measured velocities and
    the torque applied last period, and low-passes it with a first-order filter of
    bandwidth ``cutoff`` (rad/s): ``d̂ ← d̂ + α (d_k − d̂)``, ``α = cutoff Δt / (1 + cutoff Δt)``.
    """

    def __init__(self, inner: Controller, cutoff: float = 300.0, dt: float = 1e-3):
        super().__init__(inner.nominal, inner.kp, inner.kd, inner.torque_limit)
        self.inner = inner
        self.name = f"{inner.name}+dob"
        if not (cutoff > 0 and dt > 0):
            raise ValueError(f"cutoff and dt must be > 0, got {cutoff}, {dt}")
        self.cutoff, self.dt = float(cutoff), float(dt)
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self.d_hat = None
        self._v_prev = None
        self._tau_prev = None

    def command(self, t, q, v, q_d, v_d, a_d):
        if self._v_prev is not None:
            acc = (v - self._v_prev) / self.dt
            raw = (self.nominal.mass_matrix(q) @ acc + self.nominal.nonlinear(q, v)
                   - self._tau_prev)
            alpha = self.cutoff * self.dt / (1 + self.cutoff * self.dt)
            self.d_hat = raw * alpha if self.d_hat is None else self.d_hat + alpha * (raw - self.d_hat)
        tau = self.inner(t, q, v, q_d, v_d, a_d)
        if self.d_hat is not None:
            tau = tau - self.d_hat
        tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self._v_prev = np.array(v, float)
        self._tau_prev = tau
        return tau


class ExtendedStateObserver(Controller):
    """Wrap a controller with a model-based state and disturbance observer for real sensing:
    quantised positions only, ``delay`` periods old.

    Per joint the observer runs the discrete model of ``q̈ = M̂⁻¹(τ − Ĉq̇ − ĝ) + a_d`` with
    states ``(q, q̇, a_d)`` (``a_d`` the acceleration of everything the nominal model
    misses, held constant over a period). Each period it corrects its estimate of the
    state at the measurement's time with the innovation ``y − q̂`` (gains by pole
    placement, all three poles at ``exp(−bandwidth Δt)``), then predicts ``delay`` periods
    forward through the torques already applied, which compensates the measurement delay.
    The inner controller gets the predicted ``(q̂, q̂̇)``; ``M̂ â_d`` is subtracted from its
    torque, as a disturbance observer does.

    ``bandwidth`` 150 rad/s is the best of a scan on the real-sensing benchmark
    (docs/arm.md): slower, the disturbance estimate lags the Coulomb friction's reversals;
    faster, the quantisation noise comes through and the torque saturates.
    """

    def __init__(self, inner: Controller, bandwidth: float = 150.0, dt: float = 1e-3, delay: int = 1):
        super().__init__(inner.nominal, inner.kp, inner.kd, inner.torque_limit)
        if not (bandwidth > 0 and dt > 0 and delay >= 0):
            raise ValueError(f"bandwidth and dt must be > 0 and delay >= 0, got {bandwidth}, {dt}, {delay}")
        self.inner = inner
        self.name = f"{inner.name}+eso"
        self.bandwidth, self.dt, self.delay = float(bandwidth), float(dt), int(delay)
        self.gain = self._gains(bandwidth, dt)
        self.reset()

    @staticmethod
    def _gains(bandwidth: float, dt: float) -> np.ndarray:
        """Current-estimator gain ``L`` (3,): eig(A (I − L C)) = exp(−bandwidth dt), thrice."""
        A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        C = np.array([[1.0, 0.0, 0.0]])
        pole = np.exp(-bandwidth * dt)
        obs = np.vstack([C, C @ A, C @ A @ A])
        char = A @ A @ A - 3 * pole * A @ A + 3 * pole**2 * A - pole**3 * np.eye(3)  # (A − p)³
        predictor = char @ np.linalg.solve(obs, [0.0, 0.0, 1.0])                      # Ackermann
        return np.linalg.solve(A, predictor)

    def reset(self) -> None:
        self.inner.reset()
        self.x = None          # (3, n): q, q̇, a_d at the time of the next measurement
        self.applied = []      # torques applied since that time, oldest first

    def _propagate(self, x, tau):
        q, v, a_d = x
        acc = self.nominal.forward_dynamics(q, v, tau) + a_d
        v_next = v + acc * self.dt
        return np.array([q + (v + v_next) * self.dt / 2, v_next, a_d])

    def command(self, t, q, v, q_d, v_d, a_d):
        y = np.asarray(q, float)
        if self.x is None:
            self.x = np.array([y, np.zeros_like(y), np.zeros_like(y)])
            self.applied = [self.nominal.gravity(y)] * self.delay
        self.x = self.x + np.outer(self.gain, y - self.x[0])
        # The corrected state is at the measurement's time; advance it one period with the
        # oldest applied torque for the next correction, and to now through all of them.
        now = self.x.copy()
        for k, tau_k in enumerate(self.applied):
            now = self._propagate(now, tau_k)
            if k == 0:
                nxt = now.copy()
        tau = self.inner(t, now[0], now[1], q_d, v_d, a_d) - self.nominal.mass_matrix(now[0]) @ now[2]
        tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self.applied.append(tau)
        if self.delay == 0:
            nxt = self._propagate(self.x, tau)
        self.x = nxt
        self.applied = self.applied[-self.delay:] if self.delay else []
        return tau


CONTROLLERS = ("pd", "ctc", "smc", "ctc+dob", "smc+dob")
#: Controllers for real sensing (quantised, delayed positions): the extended state observer.
OBSERVED_CONTROLLERS = ("ctc+eso", "smc+eso")


def make_controller(name: str, nominal: ArmDynamics | None = None, dt: float = 1e-3,
                    **kwargs) -> Controller:
    """A controller by its CLI name (:data:`CONTROLLERS`)."""
    base = name.split("+")[0]
    classes = {"pd": PDGravity, "ctc": ComputedTorque, "smc": PDSlidingMode}
    if name not in CONTROLLERS + OBSERVED_CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS + OBSERVED_CONTROLLERS)}, "
                         f"got {name!r}")
    dob_kwargs = {k: kwargs.pop(k) for k in ("cutoff",) if k in kwargs}
    eso_kwargs = {k: kwargs.pop(k) for k in ("bandwidth", "delay") if k in kwargs}
    ctrl = classes[base](nominal, **kwargs)
    if name.endswith("+dob"):
        ctrl = DisturbanceObserver(ctrl, dt=dt, **dob_kwargs)
    elif name.endswith("+eso"):
        ctrl = ExtendedStateObserver(ctrl, dt=dt, **eso_kwargs)
    return ctrl

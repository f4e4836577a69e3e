"""The two-ball juggling simulation: PyBullet contacts, the nonlinear pan-tilt plant under
PID + feedforward, the overhead camera at 30 fps through the fast renderer, the ball
tracker and flight filter, the throw planner with run-to-run correction, and wind.

The controller side sees only encoder registers and camera frames (delayed, blurred,
noisy); the true ball state is used for physics, rendering and scoring only.

Pattern. Throws every ``h`` seconds from cups A, B, B, A, ... (ball k % 2); each flight
lasts T and lands in the other cup, which throws it again 2h after it left, so the dwell
is 2h − T and, with 2h − T ≤ h ≤ T − (2h − T), one ball is always in the air. The very
first ball B catches is fed by dropping it from rest above cup B (a helper's hand), and a
dropped ball is fed back the same way.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from functools import partial

import numpy as np

from eyehand.datasets.balls import (
    BallRenderer,
    make_background,
    overhead_camera,
    side_camera,
)
from eyehand.juggle.calibration import calibrated_tracker
from eyehand.juggle.config import JugglerConfig
from eyehand.juggle.controllers import PID
from eyehand.juggle.design import design_pid
from eyehand.juggle.estimator import (
    FlightEKF,
    predict_crossing,
    predict_plane,
    rk4_step,
)
from eyehand.juggle.identify import Identification, identify
from eyehand.juggle.planner import (
    RunToRun,
    ThrowModel,
    ThrowTarget,
    arm_angles,
    crossing_angles,
    seat_distance,
    virtual_angles,
    wrap,
)
from eyehand.juggle.plant import AxisPlant
from eyehand.juggle.release import load_release_map
from eyehand.juggle.sim_world import JugglerWorld, calibrate_restitution
from eyehand.juggle.spec import PID_DESIGN
from eyehand.juggle.tracker import TrackerConfig, associate, clutter_mask
from eyehand.juggle.velocity import AlphaBetaVelocity
from eyehand.juggle.wind import Anemometer, Wind, WindConfig
from eyehand.vision.camera import PinholeCamera

PATTERN = ("A", "B", "B", "A")


@dataclass(frozen=True)
class SimConfig:
    """Everything a run depends on besides the seed."""

    duration: float = 60.0
    balls: int = 2
    wind: WindConfig = field(default_factory=WindConfig)
    throw_interval: float = 0.43
    flight_time: float = 0.65
    catch_tilt_deg: float = -12.0
    cup_cant_deg: float = 20.0
    separation_deg: float = 9.0
    aim_radial: float = 0.0
    parallel: bool = True
    release_where_caught: bool = True
    exposure: float = 0.008
    latency: float = 0.020
    pixel_noise: float = 2.0
    clutter: int = 4
    target_restitution: float = 0.10
    model_cd_scale: float = 1.0
    use_wind_estimate: bool = True
    gamma: float = 0.3
    # the first corrections of each learner average its misses (γ_j = max(γ, 1/(j + 1))):
    # the first removes a constant launch bias whole, the next average the noise
    gamma_first: float = 1.0
    learn_gate: float = 0.12
    learn_clip: float = 0.03
    learn_lateral: bool = True
    learn_diagonal: bool = False
    learn_time: bool = False
    q_accel: float = 0.05
    wind_gain: float = 0.003
    side_camera: bool = False
    # an optional wind sensor at the rig; a launch is then solved for the slow mean-wind
    # estimate moved ``anemometer_gain`` of the way toward the sensor's last reading. What
    # the gust model predicts: an Ornstein–Uhlenbeck gust (τ 1 s) seen at the plan averages
    # e^(−t/τ) over the flight (0.165–0.815 s after the plan), 0.62 of itself, and a
    # reading 0.10 m/s off a gust of σ 0.25 m/s is worth 0.25² / (0.25² + 0.10²) = 0.86 of
    # it: 0.62 × 0.86 ≈ 0.55
    anemometer: bool = False
    anemometer_gain: float = 0.55
    horizon: float = 0.3
    throw_accel: float = 340.0
    catch_pan_accel: float = 250.0
    catch_pan_wn: float = 50.0
    release_decel: float = 500.0
    # the loop frequency ω of each axis's PID while juggling (the spec table's PID structure,
    # ζ, α and b; its ω is 150 rad/s for pan and 100 for tilt). Here the identified model's
    # feedforward carries the motion and feedback only corrects what the model misses; at
    # the spec table's ω it turns the 4096-count encoder's quantisation into ±0.1 rad/s of
    # joint-rate ripple at the release, most of the still-air landing scatter (σ 8.7 mm
    # along the throw and 14.3 across it, 120 s, seed 1; 2.6 / 2.6 at these)
    pan_wn: float = 40.0
    tilt_wn: float = 50.0
    # plan with the calibrated release (juggle.release), when it was calibrated for these settings
    release_map: bool = True

    def __post_init__(self):
        if self.balls not in (1, 2):
            raise ValueError(f"balls must be 1 or 2, got {self.balls}")
        if self.duration <= 0:
            raise ValueError(f"duration must be positive, got {self.duration}")
        if self.pan_wn <= 0 or self.tilt_wn <= 0:
            raise ValueError(f"pan_wn and tilt_wn must be positive, got {self.pan_wn}, {self.tilt_wn}")
        d = 2 * self.throw_interval - self.flight_time
        if self.balls == 2 and not (0 < d <= self.throw_interval <= self.flight_time - d):
            raise ValueError("throw_interval/flight_time do not keep one ball always in the air")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["wind"] = self.wind.to_dict()
        return d


@dataclass
class Flight:
    """One ball flight from release (or feed) to catch or drop."""

    index: int
    ball: int
    thrower: str
    catcher: str
    t_release: float
    origin: str
    slot: int = 0
    u: tuple | None = None
    ekf: FlightEKF | None = None
    predictions: list = field(default_factory=list)
    frames: int = 0
    t_contact: float | None = None
    contact_state: tuple | None = None
    estimates: list = field(default_factory=list)
    outcome: str = "flying"
    true_crossing: tuple | None = None
    observed_error: tuple | None = None
    true_error: tuple | None = None
    # world-side diagnostics, for classifying drops only (never seen by the controller)
    ball_hit: bool = False
    swaps: int = 0
    contact_gap: float | None = None
    final_error: float | None = None
    landing_miss: float | None = None
    cause: str | None = None
    free_state: tuple | None = None
    true_landing: tuple | None = None
    contact_arm: tuple | None = None
    pass_error: tuple | None = None
    seat_miss: float | None = None
    phi_release: float | None = None
    launch_state: tuple | None = None  # (t, (p, v)) of the free ball 55 ms after release (calibration)
    path: deque = field(default_factory=lambda: deque(maxlen=400))  # true (t, p), last 0.4 s

    def summary(self) -> dict:
        return {"index": self.index, "ball": self.ball, "thrower": self.thrower, "catcher": self.catcher,
                "t_release": self.t_release, "origin": self.origin, "slot": self.slot, "outcome": self.outcome,
                "frames": self.frames, "u": list(self.u) if self.u is not None else None,
                "observed_error": self.observed_error, "true_error": self.true_error,
                "pass_error": self.pass_error, "seat_miss": self.seat_miss,
                "ball_hit": self.ball_hit, "swaps": self.swaps, "contact_gap": self.contact_gap,
                "final_error": self.final_error, "true_landing": self.true_landing,
                "contact_arm": self.contact_arm,
                "last_prediction": list(self.predictions[-1][1:2]) + list(self.predictions[-1][2]) if self.predictions else None, "landing_miss": self.landing_miss, "cause": self.cause}


def classify_drop(f: Flight, cup_radius: float, capture: float | None = None) -> str:
    """Why flight ``f`` was dropped, from the world's side (scoring only; first match wins):
    it touched the other ball; the tracker fed it the other ball's image; its path never
    came within ``capture`` (the opening less the ball's radius) of a seat the catching cup
    can reach within its travel, so no controller could have caught it; it first touched
    the cup inside the opening and still left (bounce-out: the cup was where the ball came
    down, however good the prediction); the last catch prediction was > 25 mm from where
    the ball really crossed the cups' sphere; it never touched a cup although the
    prediction was good (the cup could not get there: pan travel, or a landing outside the
    cups' reach); or it first touched the cup more than the opening radius from the seat
    (rim)."""
    if f.ball_hit:
        return "ball-ball collision"
    if f.swaps:
        return "tracker swap"
    if capture is not None and f.seat_miss is not None and f.seat_miss > capture:
        return "out of reach"
    if f.t_contact is not None and f.contact_gap is not None and f.contact_gap <= cup_radius:
        return "bounce-out"
    if f.final_error is not None and f.final_error > 0.025:
        return "wrong catch point"
    if f.t_contact is None:
        return "cup not there" if f.final_error is not None else "no prediction"
    return "rim hit"


def ball_plane_pan(sim: SimConfig, slot: int) -> float:
    """Arm pan of every throw and catch of ball ``slot`` (0 or 1): ball 0 flies in the
    vertical plane at +sep, ball 1 at −sep, whichever cup throws it. A ball is caught
    and thrown again in its own plane, so the pan only swings (between the planes) while
    both balls are in the air and never with a ball sitting in a cup."""
    return math.radians(sim.separation_deg) * (1.0 if slot == 0 else -1.0)


def throw_target(sim: SimConfig, thrower: str, slot: int) -> ThrowTarget:
    """Where throw (``thrower`` cup, ball ``slot``) of the pattern should land: the
    catching cup's nominal seat, and the release azimuth with parallel planes."""
    pan = ball_plane_pan(sim, slot)
    theta_c = math.radians(sim.catch_tilt_deg)
    if sim.parallel:
        # ball ``slot`` flies along the vertical plane y = ±L cos θ'_c sin(sep): cup A
        # meets it with the arm panned ±sep, cup B with ∓sep; the throw is released at
        # the thrower's azimuth and the pan rate at release steers it along the plane
        phi_a, phi_b = pan, wrap(math.pi - pan)
        phi_r, phi_c = (phi_a, phi_b) if thrower == "A" else (phi_b, phi_a)
        return ThrowTarget(theta_c, phi_c, sim.flight_time, sim.aim_radial, phi_r)
    return ThrowTarget(theta_c, wrap(pan + (math.pi if thrower == "A" else 0.0)), sim.flight_time, sim.aim_radial)


PAN_SPIN = 0.06  # s over which the pan reaches its release rate before the windup
# s after a release during which the throwing cup may not rise past where its braking
# stopped it: a cup swung up behind its ball (the other end going down to a catch far below
# the horizon) would hit it. After 0.1 s the ball is ≥ 0.1 m from the mouth of a cup at
# any tilt, against 0.074 m of rim radius plus ball radius
RELEASE_CLEARANCE = 0.1


def _pan_profile(throw: dict, t: float):
    """Virtual pan angle, rate and acceleration of a throw released while panning: rest at
    ``phi_start`` until PAN_SPIN + D before the release, a constant-acceleration spin-up to
    ω_pan, constant ω_pan through the windup (so that the pan rate at the release is a
    settled velocity, not the end of a ramp), then braking with the tilt. None before the
    spin-up starts."""
    w_p, D, tau = throw["w_pan"], throw["D_pan"], t - throw["t_rel"]
    if tau < -D - PAN_SPIN:
        return None
    if tau < -D:
        s = tau + D + PAN_SPIN
        return throw["phi_start"] + 0.5 * w_p / PAN_SPIN * s * s, w_p * s / PAN_SPIN, w_p / PAN_SPIN
    if tau < 0:
        return throw["phi"] + w_p * tau, w_p, 0.0
    t_dec = throw["t_stop"] - throw["t_rel"]
    tau = min(tau, t_dec)
    return throw["phi"] + w_p * tau - 0.5 * w_p / t_dec * tau * tau, w_p - w_p / t_dec * tau, -w_p / t_dec


class _Axis:
    """Encoder → alpha-beta → PID with feedforward → identified actuator → plant: the spec
    table's PID with b = 1 and, given ``wn``, that loop frequency."""

    def __init__(self, cfg, ident, theta0: float, wn: float | None = None):
        self.cfg = cfg
        self.plant = AxisPlant(cfg, 1e-3, substeps=2, theta0=theta0, encoder_offset=1234)
        self.est = AlphaBetaVelocity(1e-3, cfg.encoder_counts, 1000.0)
        self.base = self.plant.register * 2 * math.pi / cfg.encoder_counts - theta0
        self.est.reset(self.plant.register, theta0 + self.base)
        self.act = ident.actuator(cfg)
        self.J, self.Fv, self.Fc = ident.J_eff, ident.F_v, ident.F_c
        self.limit = self.act.torque_limit()
        # b = 1: the reference is a smooth trajectory with its own feedforward, not a step;
        # a weight b < 1 (the spec table's pan) leaves Kp (1 − b) r dragging against it, a
        # rate lag of 8 % of the pan rate at a release
        design = dict(PID_DESIGN[cfg.name], b=1.0, **({} if wn is None else {"wn": wn}))
        self.pid = PID(design_pid(ident.J_eff, ident.F_v, **design), 1e-3, self.limit)
        self.pid.reset(theta0)
        self.hold_band = 2.0 * 2 * math.pi / cfg.encoder_counts

    def step(self, r: float, r_dot: float, r_ddot: float) -> None:
        th, _ = self.est.update(self.plant.register)
        th -= self.base
        ff = self.J * r_ddot + self.Fv * r_dot + (math.copysign(self.Fc, r_dot) if abs(r_dot) > 0.05 else 0.0)
        self.pid.u_max = max(0.1, self.limit - abs(ff))
        u = self.pid.update(r, th, None, r_dot) + ff
        if r_dot == 0.0 and r_ddot == 0.0 and abs(r - th) < self.hold_band:
            # holding still within two encoder counts: no torque, static friction holds
            # the joint. Integral action against stiction on a quantised encoder hunts in
            # a stick-slip cycle (1 ms rates of 0.1–0.3 rad/s, i.e. the cup jiggling a
            # seated ball sideways at up to 9 cm/s just before it is thrown).
            self.pid.i = 0.0
            u = 0.0
        self.plant.step(self.act.code_for_torque(u))

    @property
    def measured(self) -> float:
        return self.est.theta - self.base


class _Reference:
    """Second-order, rate- and acceleration-limited reference toward a moving target."""

    def __init__(self, theta: float, wn: float = 35.0, a_max: float = 300.0, v_max: float = 12.0):
        self.th, self.w, self.a = theta, 0.0, 0.0
        self.wn, self.a_max, self.v_max = wn, a_max, v_max

    def step(self, target: float, dt: float = 1e-3):
        a = self.wn**2 * (target - self.th) - 2 * self.wn * self.w
        a = max(-self.a_max, min(self.a_max, a))
        w = max(-self.v_max, min(self.v_max, self.w + a * dt))
        self.a = (w - self.w) / dt
        self.th += 0.5 * (self.w + w) * dt
        self.w = w
        return self.th, self.w, self.a


class _TimeOptimal:
    """Bang-bang (acceleration-limited, rate-limited) move to a fixed target: the pan's
    swing from the catch plane to the throw plane during the dwell."""

    def __init__(self, ref: _Reference, a_max: float, v_max: float):
        self.ref, self.a_max, self.v_max = ref, a_max, v_max

    def step(self, target: float, dt: float = 1e-3):
        r = self.ref
        e = target - r.th
        if abs(e) < 1e-5 and abs(r.w) <= self.a_max * dt:
            r.th, r.w, r.a = target, 0.0, 0.0
            return
        stop = r.w * r.w / (2 * self.a_max)
        if r.w * e <= 0 or abs(e) > stop + abs(r.w) * dt:
            a = math.copysign(self.a_max, e)
        else:
            a = -math.copysign(min(self.a_max, r.w * r.w / (2 * max(abs(e), 1e-6))), r.w)
        w = max(-self.v_max, min(self.v_max, r.w + a * dt))
        r.a = (w - r.w) / dt
        r.th += 0.5 * (r.w + w) * dt
        r.w = w


@dataclass(frozen=True)
class SimResult:
    config: dict
    seed: int
    catches: int
    drops: int
    feeds: int
    throws: int
    longest_run: int
    prediction_error_m: dict
    prediction_time_error_s: dict
    restitution: dict
    wall_time_s: float
    flights: list
    learning: list
    tracking: dict
    drop_causes: dict
    pass_error_m: dict = field(default_factory=dict)
    pass_time_error_s: dict = field(default_factory=dict)
    release_map: dict | None = None  # the calibrated release the planner used, if any
    travel_deg: dict | None = None  # the tilt and pan travel, ± degrees (for replaying drops)

    def to_dict(self) -> dict:
        return {"schema_version": 1, **asdict(self)}


def closest_pass(path, p, t_pred: float) -> tuple[float, float]:
    """How a predicted catch (point ``p``, time ``t_pred``) misses a true ball path
    [(t, (x, y, z))]: the distance of the path's closest approach to ``p`` (the miss a cup
    waiting at ``p`` sees) and ``t_pred`` minus the time of that approach (signed; > 0 when
    the prediction is late). The path is taken as straight between its samples."""
    T = np.asarray([a for a, _ in path], float)
    X = np.asarray([b for _, b in path], float)
    d = X[1:] - X[:-1]
    w = np.asarray(p, float) - X[:-1]
    u = np.clip(np.einsum("ij,ij->i", w, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-18), 0.0, 1.0)
    dist = np.linalg.norm(w - u[:, None] * d, axis=1)
    i = int(np.argmin(dist))
    return float(dist[i]), float(t_pred - (T[i] + u[i] * (T[i + 1] - T[i])))


@dataclass
class _View:
    """One camera of the rig, with its scene, clutter mask and calibrated tracker."""

    cam: PinholeCamera
    c_T_w: np.ndarray
    renderer: BallRenderer
    clutter: np.ndarray
    tracker: TrackerConfig
    buf: np.ndarray  # the frame being drawn


def _stats(x) -> dict:
    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], float)
    if len(x) == 0:
        return {"n": 0}
    return {"n": int(len(x)), "median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "max": float(x.max()), "mean": float(x.mean())}


class JuggleSim:
    """Build with a :class:`SimConfig` and a seed, then :meth:`run`."""

    def __init__(self, sim: SimConfig, seed: int = 0, cfg: JugglerConfig | None = None,
                 ident: Identification | None = None):
        self.sim, self.seed = sim, seed
        self.cfg = cfg or JugglerConfig()
        self.ident = ident or identify(self.cfg, seed=seed)
        self.L = self.cfg.arm.half_length
        self.rng = np.random.default_rng(seed)
        e_set, e_meas = calibrate_restitution(sim.target_restitution)
        self.restitution = {"target": sim.target_restitution, "set": e_set, "measured": e_meas}
        self.world = JugglerWorld(self.cfg.arm, self.cfg.ball, sim.balls, restitution=e_set,
                                  cant=math.radians(sim.cup_cant_deg))
        self.wind = Wind(sim.wind, seed=seed)
        self.anemometer = Anemometer(seed=seed + 104729) if sim.anemometer else None
        arm = self.cfg.arm
        poses = [overhead_camera(arm.camera_height, arm.image_width, arm.image_height, arm.camera_hfov_deg)]
        if sim.side_camera:
            poses.append(side_camera(width=arm.image_width, image_height=arm.image_height, hfov_deg=arm.camera_hfov_deg))
        self.views = [self._view(cam, c_T_w, seed + 7919 * i) for i, (cam, c_T_w) in enumerate(poses)]
        self.k_model = self.cfg.ball.k * sim.model_cd_scale
        self.model = ThrowModel(self.L, self.k_model, self.cfg.ball.gravity,
                                load_release_map(sim) if sim.release_map else None)
        # per update at most 0.02 rad of release angle, 0.5 rad/s of tilt rate and 0.05 rad of
        # pan (radial planes) or 0.2 rad/s of pan rate (parallel planes): ~1.5 and ~5 cm sideways
        self.r2r = RunToRun(sim.gamma, max_step=(0.02, 0.5, 0.2 if sim.parallel else 0.05),
                            gamma_first=sim.gamma_first)
        self.wind_estimate = np.zeros(2)
        self.catch_theta = math.radians(sim.catch_tilt_deg)
        self._J: dict = {}

    def _view(self, cam, c_T_w, seed: int) -> _View:
        """A camera with its own cluttered background, renderer, clutter mask (the report's
        image masking, from a frame of the empty scene) and tracker, its radius bias
        fitted on filmed tosses (the report's free-fall test)."""
        bg = make_background(cam.width, cam.height, clutter=self.sim.clutter, seed=seed)
        renderer = BallRenderer(cam, c_T_w, bg, radius=self.cfg.ball.radius, noise_sigma=self.sim.pixel_noise, seed=seed)
        clutter = clutter_mask(renderer.render([]))
        tracker = calibrated_tracker(renderer, self.cfg.ball, exposure=self.sim.exposure, clutter=clutter)
        return _View(cam, c_T_w, renderer, clutter, tracker, bg.copy())

    def _ekf(self) -> FlightEKF:
        v = self.views
        return FlightEKF(v[0].cam, v[0].c_T_w, self.k_model, q_accel=self.sim.q_accel,
                         more_views=[(w.cam, w.c_T_w) for w in v[1:]])

    # ----------------------------------------------------------------- planning helpers
    def _target(self, thrower: str, slot: int) -> ThrowTarget:
        return throw_target(self.sim, thrower, slot)

    def _windup(self, u, th_now: float) -> tuple[float, float]:
        """Windup start angle and duration of launch ``u``: constant ``throw_accel`` up to the
        release, or, for a cup already below that start, a gentler swing from where it is."""
        th_r, w_r = u[0], u[1]
        th_s = min(th_r - w_r * w_r / (2 * self.sim.throw_accel), th_now)
        return th_s, 2 * (th_r - th_s) / w_r

    def _launch_wind(self) -> tuple[float, float]:
        """The wind a launch is solved for: the slow mean-wind estimate, moved toward the
        anemometer's recent reading when there is one."""
        if not self.sim.use_wind_estimate:
            return (0.0, 0.0)
        w = self.wind_estimate
        gust = self.anemometer.mean() if self.anemometer is not None else None
        if gust is not None:
            w = w + self.sim.anemometer_gain * (gust - w)
        return (float(w[0]), float(w[1]))

    def _plan(self, thrower: str, slot: int, u_prev, cup_now=None):
        """Launch for throw (``thrower``, ``slot``) plus its learned offset, Ĵ, and the
        :class:`ThrowTarget` it was solved for. With
        ``cup_now`` (the cup's virtual azimuth and tilt) and ``release_where_caught``, the
        pan does not swing to the plane's release azimuth with the ball seated: the spin-up
        starts where the cup is, so the release azimuth is that plus the pan's travel during
        spin-up and windup, found by two fixed-point passes with the launch."""
        key = f"{thrower}{slot}"
        wind = self._launch_wind()
        J_prev = self._J.get(key)
        target = self._target(thrower, slot)
        if cup_now is not None and self.sim.release_where_caught and target.phi_release is not None:
            u, offset = u_prev[key], self.r2r.offset_for(key)
            for _ in range(2):
                _, D = self._windup(u + offset, cup_now[1])
                w_pan = u[2] + offset[2]
                target = replace(target, phi_release=wrap(cup_now[0] + w_pan * (D + 0.5 * PAN_SPIN)))
                u, J = self.model.solve(target, u, wind, iters=3, J=J_prev)
                J_prev = J
        else:
            u, J = self.model.solve(target, u_prev[key], wind, iters=3, J=J_prev)
        self._J[key] = J
        u_prev[key] = u
        # one learned offset per cup and plane
        return u + self.r2r.offset_for(key), J, target

    def _seat(self, cup: str, pan: float, tilt: float) -> np.ndarray:
        phi_v, th_v = virtual_angles(cup, pan, tilt)
        return self.L * np.array([math.cos(th_v) * math.cos(phi_v), math.cos(th_v) * math.sin(phi_v),
                                  math.sin(th_v)])

    def _feed_state(self, catcher: str, slot: int, t_arrive: float, t_now: float):
        """Where to drop a ball from rest so that it reaches ``catcher``'s nominal catch
        point at ``t_arrive``: found by integrating the true drop (the helper practised)."""
        phi_c = self._target("B" if catcher == "A" else "A", slot).phi_c
        p_c = self.L * np.array([math.cos(self.catch_theta) * math.cos(phi_c),
                                 math.cos(self.catch_theta) * math.sin(phi_c), math.sin(self.catch_theta)])
        fall = t_arrive - t_now
        lo, hi = 0.0, 3.0
        for _ in range(30):
            hgt = 0.5 * (lo + hi)
            st, tt = (p_c[0], p_c[1], p_c[2] + hgt, 0.0, 0.0, 0.0), 0.0
            while st[2] > p_c[2] and tt < 3.0:
                st = rk4_step(st, 0.002, self.cfg.ball.k, self.cfg.ball.gravity, 0.0, 0.0)
                tt += 0.002
            if tt > fall:
                hi = hgt
            else:
                lo = hgt
        return np.array([p_c[0], p_c[1], p_c[2] + 0.5 * (lo + hi)])

    # ----------------------------------------------------------------------- the loop
    def run(self, progress=None, trace: list | None = None) -> SimResult:
        import time as _time
        wall0 = _time.perf_counter()
        sim, L, dt = self.sim, self.L, 1e-3
        h, T = sim.throw_interval, sim.flight_time
        # plan each throw 45 ms after the catch before it (dwell 2h − T), so that the cup
        # has stopped the ball before it is moved to the throw's pose
        plan_lead = 2 * h - T - 0.045
        n_steps = int(round(sim.duration / dt))
        tilt0 = self.catch_theta  # cup A starts at its catch pose holding ball 0
        tilt = _Axis(self.cfg.tilt, self.ident.tilt, tilt0, sim.tilt_wn)
        pan = _Axis(self.cfg.pan, self.ident.pan, 0.0, sim.pan_wn)
        # the pan swings a ball sitting in a cup sideways: a 30° cone holds it against up to
        # g·tan 60° = 17 m/s² at the cup, i.e. 56 rad/s² of pan at 0.3 m (pan_swing, before
        # a throw). While catching both cups are empty (the other ball is in the air), so the
        # catching pan moves at sim.catch_pan_accel
        ref_tilt = _Reference(tilt0, wn=50.0, a_max=400.0)
        ref_pan = _Reference(0.0, wn=sim.catch_pan_wn, a_max=sim.catch_pan_accel, v_max=6.0)
        pan_swing = _TimeOptimal(ref_pan, 25.0, 3.0)
        tilt_settle = _TimeOptimal(ref_tilt, 15.0, 1.0)
        world = self.world
        world.set_arm(0.0, 0.0, tilt0, 0.0)
        world.place_ball(0, self._seat("A", 0.0, tilt0) + np.array([0, 0, 0.002]))
        t_start = 0.6
        u_prev = {f"{cup}{slot}": np.array([math.radians(10.0), 14.6,
                                            0.0 if sim.parallel else
                                            wrap(ball_plane_pan(sim, slot) + (0.0 if cup == "A" else math.pi))])
                  for cup in "AB" for slot in (0, 1)}
        flights: list[Flight] = []
        self.flights = flights
        active: list[Flight] = []
        pending_feeds: list[tuple] = []
        hist = deque(maxlen=int(sim.exposure / dt) + 3)
        state_hist = deque(maxlen=41)
        frame_queue: deque = deque()
        next_frame = 1.0 / self.cfg.arm.fps
        frame_period = 1.0 / self.cfg.arm.fps
        k_next = 0
        throw = None  # the throw in progress: dict
        clear = None  # (cup, virtual tilt it stopped at, until when) after a release
        catch_for = None  # Flight the arm is catching
        hold_target = (0.0, tilt0)
        parked: set[int] = set()  # balls the helper holds after a drop (world side only)
        if sim.balls == 2:
            pending_feeds.append((1, "B", t_start - h + T, -1))
        catches = drops = feeds = throws = 0
        run_len = longest = 0
        detections = frames_seen = 0
        true_k = self.cfg.ball.k
        for step in range(n_steps):
            t = (step + 1) * dt
            # ---------------------------------------------------------------- feeding
            for fd in list(pending_feeds):
                ball, catcher, t_arrive, idx = fd
                if t >= t_arrive - 0.3:
                    p0 = self._feed_state(catcher, idx % 2, t_arrive, t)
                    world.place_ball(ball, p0)
                    parked.discard(ball)
                    f = Flight(len(flights), ball, "feed", catcher, t, "feed", slot=idx % 2)
                    f.ekf = self._ekf()
                    f.ekf.start(t, p0, (0, 0, 0), self.wind_estimate, sigma_p=0.02, sigma_v=0.05)
                    flights.append(f)
                    active.append(f)
                    pending_feeds.remove(fd)
                    feeds += 1
            # ---------------------------------------------------------------- schedule
            # on the 1 ms control clock, as t is: 0.6 + k 0.43 in floating point lands a hair
            # after its step for 7 % of k, and that release step then got the windup's
            # acceleration instead of the release's deceleration: a 3 % faster, 40–60 mm long
            # throw
            t_k = round((t_start + k_next * h) / dt) * dt
            cup_k = PATTERN[k_next % 4]
            if throw is None and t >= t_k - plan_lead:
                # plan throw k from the cup's current pose
                cup_now = virtual_angles(cup_k, ref_pan.th, ref_tilt.th)
                u, J, target = self._plan(cup_k, k_next % 2, u_prev, cup_now)
                th_r, w_r, third = u
                # a cup already below the windup pose swings up from where it is, with a
                # gentler, longer windup that must start earlier (else the reference jumps)
                th_s, D = self._windup(u, cup_now[1])
                phi_rel = target.phi_release
                phi, w_pan = (third, 0.0) if phi_rel is None else (phi_rel, third)
                throw = {"k": k_next, "cup": cup_k, "u": u, "J": J, "t_rel": t_k, "D": D, "th_s": th_s,
                         "released": False, "t_stop": t_k + w_r / sim.release_decel,
                         "phi": phi, "w_pan": w_pan, "D_pan": D, "phi_release": phi_rel,
                         "phi_start": phi - w_pan * (D + 0.5 * PAN_SPIN)}
            # ---------------------------------------------------------------- references
            if throw is not None and not throw.get("started") and t >= throw["t_rel"] - throw["D"]:
                # windup from wherever the cup really is (at or below the planned pose)
                _, th_now = virtual_angles(throw["cup"], ref_pan.th, ref_tilt.th)
                throw["th_s"] = min(th_now, throw["th_s"] + 0.02)
                throw["D"] = 2 * (throw["u"][0] - throw["th_s"]) / throw["u"][1]
                throw["started"] = True
            if throw is not None and throw.get("started"):
                cup = throw["cup"]
                th_r, w_r = throw["u"][:2]
                ph_r, w_p = throw["phi"], throw["w_pan"]
                tau = t - throw["t_rel"]
                if tau < 0:
                    acc = w_r / throw["D"]
                    s_ = tau + throw["D"]
                    thv, wv, av = throw["th_s"] + 0.5 * acc * s_**2, acc * s_, acc
                elif t <= throw["t_stop"]:
                    thv, wv, av = th_r + w_r * tau - 0.5 * sim.release_decel * tau**2, w_r - sim.release_decel * tau, -sim.release_decel
                else:
                    thv, wv, av = None, None, None
                if thv is not None:
                    phv, pwv, pav = _pan_profile(throw, t) if w_p != 0.0 else (ph_r, 0.0, 0.0)
                    pan_a, tilt_a = arm_angles(cup, phv, thv)
                    sgn = 1.0 if cup == "A" else -1.0
                    ref_tilt.th, ref_tilt.w, ref_tilt.a = tilt_a, sgn * wv, sgn * av
                    if w_p == 0.0:
                        pan_swing.step(pan_a)
                    else:
                        ref_pan.th, ref_pan.w, ref_pan.a = pan_a, pwv, pav
                    if not throw["released"] and tau >= 0:
                        throw["released"] = True
                        throws += 1
                        b = throw["k"] % 2 if throw["k"] % 2 < sim.balls else None
                        if b is not None and (b in parked or any(g.ball == b for g in active if g.outcome == "flying")):
                            b = None  # that ball is with the helper or still in the air: the cup is empty
                        catcher = "B" if cup == "A" else "A"
                        f = Flight(len(flights), b if b is not None else -1, cup, catcher, t, "throw",
                                   slot=throw["k"] % 2, u=tuple(float(x) for x in throw["u"]))
                        f.J = throw["J"]
                        f.phi_release = throw["phi_release"]
                        p_r, v_r = self.model.release_state(throw["u"], throw["phi_release"])
                        f.ekf = self._ekf()
                        f.ekf.start(t, p_r, v_r, self.wind_estimate)
                        flights.append(f)
                        if b is not None:
                            active.append(f)
                        else:
                            f.outcome = "empty"
                else:
                    ref_tilt.w = ref_tilt.a = 0.0
                    if throw["w_pan"] != 0.0:
                        ref_pan.w = ref_pan.a = 0.0
                    clear = (cup, th_r + w_r * w_r / (2 * sim.release_decel), throw["t_rel"] + RELEASE_CLEARANCE)
                    throw = None
                    k_next += 1
            if throw is None or not throw.get("started"):
                # catching or holding
                target = hold_target
                # serve the flight that comes down first
                cands = [f for f in active if f.outcome == "flying" and f.t_release < t]
                cands.sort(key=lambda f: f.predictions[-1][1] if f.predictions else f.t_release + T)
                catch_for = cands[0] if cands else None
                if throw is not None:
                    # planned, not started: hold the tilt and bring the pan to the throw's
                    # so that it is still when the ball leaves
                    # and lower the cup, gently (the ball must not lift off), to the windup
                    # pose from which a constant sim.throw_accel reaches the release
                    th_r, w_r = throw["u"][:2]
                    ph_r = throw["phi_start"]
                    th_wind = th_r - w_r * w_r / (2 * sim.throw_accel)
                    _, th_now = virtual_angles(throw["cup"], ref_pan.th, ref_tilt.th)
                    target = (None, hold_target[1])
                    if th_now > th_wind:
                        tilt_settle.step(arm_angles(throw["cup"], ph_r, th_wind)[1])
                    else:
                        ref_tilt.w = ref_tilt.a = 0.0
                    spin = _pan_profile(throw, t) if throw["w_pan"] != 0.0 else None
                    if spin is None:
                        pan_swing.step(arm_angles(throw["cup"], ph_r, 0.0)[0])
                    else:
                        ref_pan.th, ref_pan.w, ref_pan.a = arm_angles(throw["cup"], spin[0], 0.0)[0], spin[1], spin[2]
                elif catch_for is not None and catch_for.predictions:
                    _, pc_t, pc = catch_for.predictions[-1]
                    if t < pc_t - 0.03:
                        phi_c, th_c = crossing_angles(type("C", (), {"p": pc})(), L)
                        target = arm_angles(catch_for.catcher, phi_c, th_c)
                        hold_target = target
                elif catch_for is not None:
                    phi_n = self._target("B" if catch_for.catcher == "A" else "A", catch_for.slot).phi_c
                    target = arm_angles(catch_for.catcher, phi_n, self.catch_theta)
                    hold_target = target
                if throw is None:
                    th_cmd = max(-self.cfg.tilt.travel, min(self.cfg.tilt.travel, target[1]))
                    if clear is not None and t < clear[2]:
                        cup_c, th_stop, _ = clear
                        th_cmd = min(th_cmd, th_stop) if cup_c == "A" else max(th_cmd, -th_stop)
                    ref_tilt.step(th_cmd)
                if target[0] is not None:
                    ref_pan.step(max(-self.cfg.pan.travel, min(self.cfg.pan.travel, target[0])))
            # ---------------------------------------------------------------- plant + physics
            tilt.step(ref_tilt.th, ref_tilt.w, ref_tilt.a)
            pan.step(ref_pan.th, ref_pan.w, ref_pan.a)
            world.set_arm(pan.plant.theta, pan.plant.omega, tilt.plant.theta, tilt.plant.omega)
            w_true = self.wind.at(t)
            if self.anemometer is not None:
                self.anemometer.step(t, w_true)
            states = world.step(w_true)
            hist.append([s[0] for s in states])
            state_hist.append(states)
            for f in active:
                if f.t_contact is None and f.outcome == "flying" and t > f.t_release + 0.15 \
                        and world.touching_arm(f.ball):
                    f.t_contact = t
                    back = min(len(state_hist), 41)
                    f.contact_state = (t - (back - 1) * dt, state_hist[-back][f.ball])
                    seat = self._seat(f.catcher, pan.plant.theta, tilt.plant.theta)
                    f.contact_gap = float(np.linalg.norm(np.asarray(states[f.ball][0]) - seat))
                    f.contact_arm = (pan.plant.theta, tilt.plant.theta, ref_pan.th, ref_tilt.th)
            for f in active:
                if f.origin == "throw" and f.launch_state is None and t >= f.t_release + 0.055 \
                        and not world.touching_arm(f.ball):
                    f.launch_state = (t, states[f.ball])
                # the last free-flight state well above the cups (for scoring flights that
                # never touched a cup)
                if f.outcome == "flying" and f.t_contact is None and f.ball >= 0:
                    pz, vz = states[f.ball][0][2], states[f.ball][1][2]
                    if vz < 0 and pz > 0.1 and t > f.t_release + 0.1:
                        f.free_state = (t, states[f.ball])
            if sim.balls == 2 and world.touching_balls():
                for f in active:
                    if f.outcome == "flying" and f.t_contact is None:
                        f.ball_hit = True
            if trace is not None and step % 5 == 0:
                trace.append((t, pan.plant.theta, tilt.plant.theta, ref_tilt.th, [tuple(s[0]) for s in states],
                              [tuple(s[1]) for s in states]))
            # ---------------------------------------------------------------- camera
            if t >= next_frame - 1e-9:
                t_mid = t - sim.exposure / 2
                n_back = int(round(sim.exposure / dt))
                if len(hist) > n_back:
                    paths = [np.array([hist[-1 - n_back][i], hist[-1][i]]) for i in range(len(states))
                             if i not in parked]
                    imgs = [v.renderer.render(paths, out=v.buf).copy() for v in self.views]
                    truth = [np.asarray(hist[-1 - n_back // 2][i]) for i in range(len(states))]
                    frame_queue.append((t + sim.latency, t_mid, imgs, truth))
                next_frame += frame_period
            while frame_queue and frame_queue[0][0] <= t + 1e-9:
                _, t_mid, imgs, truth = frame_queue.popleft()
                frames_seen += 1
                tracked = [f for f in active if f.outcome == "flying" and f.ekf is not None and t_mid >= f.t_release]
                for vi, img in enumerate(imgs):
                    live = []
                    for f in tracked:
                        f.ekf.predict(t_mid)
                        z, _ = f.ekf.measurement(view=vi)
                        if 0 < z[2] < 200:
                            live.append((f, z))
                    pairs = self._associate(img, live, vi)
                    for f, z in live:
                        zm = pairs.get(f.index)
                        if zm is None:
                            continue
                        if sim.balls == 2:
                            # scoring only: was the detection the other ball's?
                            own = f.ekf.measurement(np.r_[truth[f.ball], np.zeros(5)], view=vi)[0]
                            other = f.ekf.measurement(np.r_[truth[1 - f.ball], np.zeros(5)], view=vi)[0]
                            uv = np.asarray(zm[:2])
                            if np.linalg.norm(uv - other[:2]) < np.linalg.norm(uv - own[:2]):
                                f.swaps += 1
                        f.ekf.update(t_mid, zm[:3], occluded=zm[3], view=vi)
                        if vi == 0:
                            f.estimates.append((t_mid, f.ekf.x.copy(), zm))
                            f.frames += 1
                        detections += 1
                for f in tracked:
                    if not (0 < f.ekf.measurement()[0][2] < 200):
                        continue
                    c = f.ekf.crossing(L)
                    if c is not None:
                        f.predictions.append((t, c.t, c.p))
                        # a slow average: one flight's wind state says little about the gust of the
                        # moment (rms error 0.31 m/s against 0.35 for the mean itself), so the launch
                        # is solved for the mean wind, which the average estimates
                        self.wind_estimate = (1 - sim.wind_gain) * self.wind_estimate + sim.wind_gain * f.ekf.x[6:8] \
                            if f.ekf.n_updates > 5 else self.wind_estimate
            # ---------------------------------------------------------------- bookkeeping
            for f in list(active):
                if f.outcome != "flying":
                    active.remove(f)
                    continue
                p_true = states[f.ball][0]
                f.path.append((t, tuple(p_true)))
                last_pred = f.predictions[-1][1] if f.predictions else f.t_release + T
                # score 150 ms after the catch, or once the catching cup starts its next
                # throw (short dwells start the windup sooner): is the ball resting in the cup?
                throwing = throw is not None and throw.get("started") and throw["cup"] == f.catcher \
                    and t > last_pred - 0.05
                if p_true[2] < -0.6 or t > last_pred + 0.15 or throwing:
                    # scored by the world, not the controller
                    seat = self._seat(f.catcher, pan.plant.theta, tilt.plant.theta)
                    v_true = states[f.ball][1]
                    ok = (np.linalg.norm(np.asarray(p_true) - seat) < 0.045 and np.linalg.norm(v_true) < 1.5)
                    self._score(f, true_k, w_true)
                    f.path.clear()  # only needed for scoring
                    if not ok:
                        f.cause = classify_drop(f, self.cfg.arm.cup_inner_radius,
                                                self.cfg.arm.cup_inner_radius - self.cfg.ball.radius)
                    if ok:
                        f.outcome = "caught"
                        catches += 1
                        run_len += 1
                        longest = max(longest, run_len)
                    else:
                        f.outcome = "dropped"
                        drops += 1
                        run_len = 0
                        world.place_ball(f.ball, (3.0 + f.ball, 3.0, 0.0))
                        parked.add(f.ball)
                        # the helper feeds it to where it would have landed after its next throw
                        nxt = next(j for j in range(k_next, k_next + 8)
                                   if j % 2 == f.ball % 2 and t_start + j * h > t + 0.9 - T and j >= k_next)
                        catcher_n = PATTERN[(nxt + 2) % 4]
                        pending_feeds.append((f.ball, catcher_n, t_start + nxt * h + T, nxt))
                    if f.origin == "throw" and f.observed_error is not None \
                            and max(abs(f.observed_error[0]), abs(f.observed_error[1])) < sim.learn_gate:
                        e = np.asarray(f.observed_error, float)
                        if not sim.learn_lateral:
                            e[1] = 0.0  # lateral misses are gust/roll noise the cup's pan absorbs
                        J = f.J
                        if sim.learn_diagonal:
                            # radial miss through the release angle only, lateral through the
                            # pan only; the flight-time miss is left alone (the cup waits)
                            J = np.diag([f.J[0, 0], f.J[1, 2], 1.0])[:, [0, 2, 1]]
                            e = e.copy()
                            e[2] = 0.0
                        # robust step: each miss clipped to ±learn_clip, so one gusty or
                        # disturbed throw moves the launch by a bounded amount
                        e = np.clip(e, -sim.learn_clip, sim.learn_clip)
                        if not sim.learn_time:
                            # correct where the ball lands, leave its flight time free (the
                            # catching cup waits): the least-norm launch change, Ĵ[:2]⁺ e[:2]
                            J, e = J[:2], e[:2]
                        self.r2r.update(f"{f.thrower}{f.slot}", J, e)
                    active.remove(f)
            if progress is not None and step % 10000 == 0:
                progress(t, catches, drops)
        world.close()
        causes: dict = {}
        for fl in flights:
            if fl.outcome == "dropped":
                causes[fl.cause] = causes.get(fl.cause, 0) + 1
        pred_err = [fl.true_error[0] for fl in flights if fl.true_error]
        time_err = [fl.true_error[1] for fl in flights if fl.true_error]
        pass_err = [fl.pass_error[0] for fl in flights if fl.pass_error]
        pass_time = [abs(fl.pass_error[1]) for fl in flights if fl.pass_error]
        self.flights = flights
        return SimResult(
            sim.to_dict(), self.seed, catches, drops, feeds, throws, longest,
            _stats(pred_err), _stats(time_err), self.restitution, _time.perf_counter() - wall0,
            [fl.summary() for fl in flights], self.r2r.history,
            {"frames": frames_seen, "detections": detections}, causes, _stats(pass_err), _stats(pass_time),
            self.model.release.to_dict() if self.model.release is not None else None,
            {"tilt": math.degrees(self.cfg.tilt.travel), "pan": math.degrees(self.cfg.pan.travel)})

    def _associate(self, img, live, view: int = 0) -> dict:
        """Detections in camera ``view`` for the flights in ``live`` [(flight, predicted
        (u, v, r))], by flight index (see :func:`eyehand.juggle.tracker.associate`)."""
        v = self.views[view]
        return associate(img, [(f.index, z, partial(f.ekf.gate, view=view)) for f, z in live], v.tracker,
                         camera=v.cam, clutter=v.clutter)

    def _score(self, f: Flight, true_k: float, w_true) -> None:
        """Compare the prediction made ``horizon`` before the true catch with the true
        free-flight crossing, and record the tracker-observed landing error for learning."""
        L, sim = self.L, self.sim
        if f.origin == "throw" and f.ekf is not None and f.ekf.n_updates >= 5:
            # the learning signal: where the tracker's final fit says the ball came down
            # through the catch height (radial, lateral, time miss)
            tgt = self._target(f.thrower, f.slot)
            z_t = L * math.sin(tgt.theta_c)
            above = [(te, x) for te, x, _ in f.estimates if x[2] > z_t + 0.05 and x[5] < 0]
            c_obs = None
            if above:
                te, x = above[-1]
                c_obs = predict_plane(te, x[:6], z_t, f.ekf.k, 9.81, x[6:8])
            if c_obs is not None:
                f.observed_error = tuple(float(x) for x in self.model.landing_error(c_obs, f.t_release, tgt))
        if f.contact_state is None and f.free_state is None:
            return
        # the true free flight from 40 ms before the ball first touched a cup (or from the
        # last free state above the cups, if it never touched one)
        t0, (p0, v0) = f.contact_state if f.contact_state is not None else f.free_state
        c = predict_crossing(t0, tuple(p0) + tuple(v0), L, true_k, 9.81, (w_true[0], w_true[1]), h=0.002)
        if c is None:
            return
        f.true_crossing = (c.t, c.p)
        if f.predictions:
            f.final_error = float(np.linalg.norm(np.asarray(f.predictions[-1][2]) - np.asarray(c.p)))
        tgt = self._target(f.thrower, f.slot) if f.thrower != "feed" else None
        if tgt is not None:
            nominal = self.L * np.array([math.cos(tgt.theta_c) * math.cos(tgt.phi_c),
                                         math.cos(tgt.theta_c) * math.sin(tgt.phi_c), math.sin(tgt.theta_c)])
            f.landing_miss = float(np.linalg.norm(nominal - np.asarray(c.p)))
            cz = predict_plane(t0, tuple(p0) + tuple(v0), nominal[2], true_k, 9.81, (w_true[0], w_true[1]), h=0.002)
            if cz is not None:
                f.true_landing = tuple(float(x) for x in self.model.landing_error(cz, f.t_release, tgt))
        # the ball's true path: the recorded one until t0, then the free flight it would
        # have flown on had no cup been in the way
        path = [(tp, pp) for tp, pp in f.path if tp <= t0]
        s, tp = tuple(p0) + tuple(v0), t0
        for _ in range(250):
            s, tp = rk4_step(s, 0.001, true_k, 9.81, w_true[0], w_true[1]), tp + 0.001
            path.append((tp, s[:3]))
        # how close it came to a seat the catching cup can reach at all (its travel)
        f.seat_miss = float(seat_distance(np.array([pp for _, pp in path]), L, 0.0 if f.catcher == "A" else math.pi,
                                          self.cfg.tilt.travel, self.cfg.pan.travel).min())
        before = [pr for pr in f.predictions if pr[0] <= c.t - sim.horizon]
        if before and f.contact_state is not None:
            _, tc, pc = before[-1]
            # against where and when the ball crosses the cups' sphere, and against its path
            f.true_error = (float(np.linalg.norm(np.asarray(pc) - np.asarray(c.p))), abs(tc - c.t))
            f.pass_error = closest_pass(path, pc, tc)

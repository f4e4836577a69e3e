"""The calibrated release: how a ball really leaves a braking cup, against the planner's model.

:func:`eyehand.juggle.planner.release_state` lets the ball go at the planned instant with the
cup's velocity. In the simulation it does not: it stays in the cup a
little longer, sliding out along the cone while the cup brakes, so it flies as if it had
left 6 mm further along the tilt motion, 0.03 m/s slower along the arm and 0.02 m/s faster
along the tilt motion, and 0.3 m/s faster still per radian of release angle above the
pattern's (measured at the pattern's 0.65 s throw).

A :class:`ReleaseMap` corrects the model's release state by an affine function of the
launch u = (θ'_r, ω_r, ω_pan), expressed in the cup's frame at release (along the arm,
along the tilt motion, sideways): Δ(p, v) = a + B (u − u_ref). It is fitted on calibration
throws filmed on the bench (:func:`calibrate`): the juggling rig throws in still air with
fixed launch offsets, and the ball's free flight 55 ms after the release, integrated back
to the planned release instant, is the state the model should have launched (the same kind
of ground truth as the tracker's radius calibration, which uses tosses of known path). The
fitted map ships as ``release_map.json`` beside this module, with the settings it was
calibrated under; a rig with other settings (flight time, accelerations, cup cant, loop
gains) gets no map (:func:`load_release_map`). Regenerate it with
``python tools/juggle_release_calibration.py``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from eyehand.juggle.config import JugglerConfig
from eyehand.juggle.estimator import rk4_step
from eyehand.juggle.planner import release_state

MAP_PATH = Path(__file__).with_name("release_map.json")
# the SimConfig fields the way a ball leaves the cup depends on
SETTINGS = ("flight_time", "throw_interval", "catch_tilt_deg", "cup_cant_deg", "separation_deg", "parallel",
            "throw_accel", "release_decel", "pan_wn", "tilt_wn")
# launch offsets of the calibration throws: (release angle rad, release rate rad/s, pan rate
# rad/s), each moving the landing by ~2 cm, so that the throws are still caught and thrown
# again from the pattern's poses
OFFSETS = ((0.0, 0.0, 0.0), (0.015, 0.0, 0.0), (-0.015, 0.0, 0.0), (0.0, 0.15, 0.0), (0.0, -0.15, 0.0),
           (0.0, 0.0, 0.15), (0.0, 0.0, -0.15))


def cup_frame(phi: float, theta: float) -> np.ndarray:
    """Rows: unit vectors along the arm (outward), along the tilt motion, and sideways
    (the pan motion) at a cup at virtual angles (φ', θ')."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([[ct * cp, ct * sp, st], [-st * cp, -st * sp, ct], [-sp, cp, 0.0]])


@dataclass(frozen=True)
class ReleaseMap:
    """Δ(p, v) = a + B (u − u_ref) in the cup frame, added to the model's release state.

    ``a`` is (6,) (position m, velocity m/s), ``B`` (6, 3), ``u_ref`` (3,)."""

    u_ref: tuple
    a: tuple
    B: tuple
    settings: dict
    rms: tuple = ()  # the fit's residual rms per component (cup frame: p m, v m/s)
    throws: int = 0

    def delta(self, u) -> np.ndarray:
        return np.asarray(self.a) + np.asarray(self.B) @ (np.asarray(u, float) - np.asarray(self.u_ref))

    def state(self, u, L: float, phi_release: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The ball's effective release position and velocity for launch ``u`` (the
        arguments of :func:`~eyehand.juggle.planner.release_state`)."""
        p, v = release_state(u, L, phi_release)
        R = cup_frame(u[2] if phi_release is None else phi_release, u[0])
        d = self.delta(u)
        return p + R.T @ d[:3], v + R.T @ d[3:]

    @classmethod
    def fit(cls, us, phis, p_true, v_true, L: float, settings: dict | None = None) -> ReleaseMap:
        """Least-squares map from launches ``us`` (n, 3), released at azimuths ``phis``
        (n,; the fixed release azimuth of each throw), to the effective release states
        (``p_true``, ``v_true``, (n, 3) each) they really gave."""
        us = np.asarray(us, float)
        if len(us) < 8:
            raise ValueError(f"a release map needs at least 8 throws, got {len(us)}")
        D = []
        for u, ph, p, v in zip(us, phis, np.asarray(p_true, float), np.asarray(v_true, float)):
            p0, v0 = release_state(u, L, ph)
            R = cup_frame(ph, u[0])
            D.append(np.r_[R @ (p - p0), R @ (v - v0)])
        D = np.asarray(D)
        u_ref = us.mean(axis=0)
        X = np.c_[np.ones(len(us)), us - u_ref]
        keep = np.ones(len(us), bool)
        for _ in range(3):
            # drop throws from disturbed poses (a ball that was not seated): any residual
            # beyond 5 robust σ (MAD) of its component
            coef, *_ = np.linalg.lstsq(X[keep], D[keep], rcond=None)
            r = D - X @ coef
            mad = 1.4826 * np.median(np.abs(r[keep] - np.median(r[keep], axis=0)), axis=0)
            keep = np.all(np.abs(r) <= 5 * np.maximum(mad, 1e-9), axis=1)
        coef, *_ = np.linalg.lstsq(X[keep], D[keep], rcond=None)
        rms = np.sqrt(np.mean((D[keep] - X[keep] @ coef) ** 2, axis=0))
        return cls(tuple(u_ref), tuple(coef[0]), tuple(map(tuple, coef[1:].T)), dict(settings or {}),
                   tuple(rms), int(keep.sum()))

    def to_dict(self) -> dict:
        return {"u_ref": list(self.u_ref), "a": list(self.a), "B": [list(r) for r in self.B],
                "settings": self.settings, "rms": list(self.rms), "throws": self.throws}

    @classmethod
    def from_dict(cls, d: dict) -> ReleaseMap:
        return cls(tuple(d["u_ref"]), tuple(d["a"]), tuple(map(tuple, d["B"])), dict(d["settings"]),
                   tuple(d.get("rms", ())), int(d.get("throws", 0)))


def settings_of(sim) -> dict:
    """The settings of ``sim`` (a :class:`~eyehand.juggle.sim.SimConfig`) a map depends on."""
    return {k: getattr(sim, k) for k in SETTINGS}


def load_release_map(sim, path: Path = MAP_PATH) -> ReleaseMap | None:
    """The shipped map if it was calibrated under ``sim``'s settings, else None (it was
    calibrated with the default :class:`~eyehand.juggle.config.JugglerConfig`: arm, cups
    and ball)."""
    if not path.exists():
        return None
    m = ReleaseMap.from_dict(json.loads(path.read_text()))
    mine = settings_of(sim)
    same = all(k in m.settings and (m.settings[k] == mine[k] if isinstance(mine[k], bool)
                                    else math.isclose(m.settings[k], mine[k])) for k in SETTINGS)
    return m if same else None


def back_to_release(t0: float, state, t_release: float, k: float, g: float = 9.81):
    """Integrate the still-air drag model from ``state`` at ``t0`` back to ``t_release``."""
    n = max(1, round((t0 - t_release) / 1e-3))
    h = -(t0 - t_release) / n
    s = tuple(float(x) for x in state)
    for _ in range(n):
        s = rk4_step(s, h, k, g, 0.0, 0.0)
    return np.array(s[:3]), np.array(s[3:])


def calibration_throws(sim, seed: int = 0, offset=(0.0, 0.0, 0.0), cfg=None) -> list[dict]:
    """Throws of the juggling rig in still air, without learning, every launch moved by
    ``offset``; for each, its launch, release azimuth and effective release state (from
    the ball's true free flight, the bench camera's measurement)."""
    from eyehand.juggle.sim import JuggleSim
    from eyehand.juggle.wind import WindConfig

    sim = replace(sim, wind=WindConfig("none"), gamma=0.0, gamma_first=0.0, release_map=False)
    s = JuggleSim(sim, seed=seed, cfg=cfg)
    for key in ("A0", "A1", "B0", "B1"):
        s.r2r.offset[key] = np.asarray(offset, float)
    s.run()
    out = []
    for f in s.flights:
        if f.origin != "throw" or f.ball < 0 or f.launch_state is None or f.phi_release is None:
            continue
        t0, (p0, v0) = f.launch_state
        p, v = back_to_release(t0, tuple(p0) + tuple(v0), f.t_release, s.cfg.ball.k, s.cfg.ball.gravity)
        out.append({"u": list(f.u), "phi_release": f.phi_release, "p": p.tolist(), "v": v.tolist()})
    return out


def calibrate(sim, seed: int = 0, offsets=OFFSETS, cfg=None, processes: int = 1) -> ReleaseMap:
    """Fit a :class:`ReleaseMap` for ``sim``'s settings on calibration throws at each of
    ``offsets`` (one still-air run of ``sim.duration`` each)."""
    cfg = cfg or JugglerConfig()
    jobs = [(sim, seed, o, cfg) for o in offsets]
    if processes > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(processes) as pool:
            runs = pool.starmap(calibration_throws, jobs)
    else:
        runs = [calibration_throws(*j) for j in jobs]
    th = [x for r in runs for x in r]
    return ReleaseMap.fit([x["u"] for x in th], [x["phi_release"] for x in th], [x["p"] for x in th],
                          [x["v"] for x in th], cfg.arm.half_length, settings_of(sim))

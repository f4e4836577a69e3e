"""Wind fields for the juggler: none, steady, or gusty (steady mean plus an
Ornstein–Uhlenbeck gust per horizontal axis), all horizontal, seeded and reproducible."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass

import numpy as np

WIND_KINDS = ("none", "steady", "gusty")


@dataclass(frozen=True)
class WindConfig:
    """``speed`` is the mean speed (m/s), ``direction`` the heading in rad (None: drawn from
    the seed); gusts have standard deviation ``gust_sigma`` (m/s, per axis) and correlation
    time ``gust_tau`` (s)."""

    kind: str = "none"
    speed: float = 0.5
    direction: float | None = None
    gust_sigma: float = 0.25
    gust_tau: float = 1.0

    def __post_init__(self):
        if self.kind not in WIND_KINDS:
            raise ValueError(f"wind must be one of {WIND_KINDS}, got {self.kind!r}")
        if self.speed < 0 or self.gust_sigma < 0 or self.gust_tau <= 0:
            raise ValueError("wind speed and gust_sigma must be >= 0 and gust_tau > 0")

    def to_dict(self) -> dict:
        return asdict(self)


class Wind:
    """Sampled at a fixed step ``dt``; :meth:`at` returns the (3,) air velocity at time t
    (times must be non-decreasing, as in a simulation)."""

    def __init__(self, cfg: WindConfig, seed: int = 0, dt: float = 1e-3):
        self.cfg = cfg
        rng = np.random.default_rng(seed)
        heading = rng.uniform(0, 2 * math.pi) if cfg.direction is None else cfg.direction
        speed = 0.0 if cfg.kind == "none" else cfg.speed
        self.mean = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
        self._rng = rng
        self._dt = dt
        self._t = 0.0
        self._gust = np.zeros(3)
        self._a = math.exp(-dt / cfg.gust_tau)
        self._s = cfg.gust_sigma * math.sqrt(1 - self._a**2)

    def at(self, t: float) -> np.ndarray:
        if self.cfg.kind == "gusty":
            while self._t + self._dt <= t + 1e-12:
                self._gust[:2] = self._a * self._gust[:2] + self._s * self._rng.standard_normal(2)
                self._t += self._dt
        return self.mean + self._gust


class Anemometer:
    """A wind sensor at the rig (optional; the report had none): the horizontal wind through
    a first-order lag of ``tau`` s, sampled every ``period`` s with Gaussian noise of
    ``sigma`` m/s per axis. :meth:`mean` averages the samples of the last ``window`` s;
    by default that is the last sample alone: on gusts of σ 0.25 m/s and τ 1 s it is
    0.10 m/s (rms) off the wind of the moment, a 0.4 s average 0.15 m/s (it lags by half
    its window more than the sensor does).

    The simulated wind is uniform in space, so the sensor feels the very air the balls fly
    through. That is optimistic: outdoors a gust changes over the metre between sensor and
    ball."""

    def __init__(self, *, tau: float = 0.1, period: float = 0.05, sigma: float = 0.05, window: float = 0.05,
                 seed: int = 0):
        if not (tau > 0 and period > 0 and sigma >= 0 and window >= period):
            raise ValueError("anemometer needs tau > 0, period > 0, sigma >= 0 and window >= period")
        self.tau, self.period, self.sigma = tau, period, sigma
        self._rng = np.random.default_rng(seed)
        self._lagged = None
        self._t = None
        self._next = 0.0
        self._samples: deque = deque(maxlen=max(1, round(window / period)))

    def step(self, t: float, wind) -> None:
        """Advance to time ``t`` with the true wind ``wind`` (3,) there."""
        w = np.asarray(wind, float)[:2]
        if self._lagged is None:
            self._lagged, self._t = w.copy(), t
        self._lagged += (w - self._lagged) * min(1.0, (t - self._t) / self.tau)
        self._t = t
        if t >= self._next:
            self._samples.append(self._lagged + self.sigma * self._rng.standard_normal(2))
            self._next = t + self.period

    def mean(self) -> np.ndarray | None:
        """The mean of the last ``window`` s of samples, or None before the first."""
        return np.mean(self._samples, axis=0) if self._samples else None

"""Wind fields for the juggler: none, steady, or gusty (steady mean plus an
Ornstein–Uhlenbeck gust per horizontal axis), all horizontal, seeded and reproducible."""

from __future__ import annotations

import math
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

"""Visibility checks: are the features in front of the camera and inside the image?

A servo loop calls :func:`check_visibility` every iteration and stops safely, with the
reason, the first time it fails; continuing would use a meaningless interaction matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Visibility:
    """Result of a visibility check. ``reason`` is empty when ``ok``."""

    ok: bool
    reason: str = ""

    def to_dict(self) -> dict:
        return {"ok": self.ok, "reason": self.reason}


def check_visibility(uv, Z, width: int, height: int, margin: float = 0.0) -> Visibility:
    """Check that every point is in front of the camera and inside the image.

    Parameters
    ----------
    uv : (N, 2) array
        Pixel coordinates (pixel centres at integers).
    Z : (N,) array
        Depths along the optical axis, metres.
    width, height : int
        Image size; a point is inside when ``-0.5 + margin <= u <= width - 0.5 - margin``
        (and the same for v).
    margin : float
        Pixels kept free along the border.
    """
    uv = np.asarray(uv, dtype=float)
    Z = np.broadcast_to(np.asarray(Z, dtype=float), (len(uv),))
    behind = np.flatnonzero(~(Z > 0))
    if behind.size:
        return Visibility(False, f"point(s) {behind.tolist()} behind the camera (Z <= 0)")
    lo = -0.5 + margin
    out = np.flatnonzero(
        ~np.isfinite(uv).all(axis=1)
        | (uv[:, 0] < lo) | (uv[:, 0] > width - 0.5 - margin)
        | (uv[:, 1] < lo) | (uv[:, 1] > height - 0.5 - margin)
    )
    if out.size:
        return Visibility(False, f"point(s) {out.tolist()} left the {width}x{height} image")
    return Visibility(True)

"""Point features and their interaction matrix (image Jacobian).

A point feature is ``(x, y) = (X/Z, Y/Z)`` in normalised image coordinates; N points stack
into ``s = [x1, y1, x2, y2, ...]`` of shape ``(2N,)``. The interaction matrix ``L`` maps the
camera twist ``v_c = [v, w]`` (camera frame, target fixed) to ``ds/dt = L v_c``.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches",
IEEE Robotics & Automation Magazine 13(4), 2006, eq. (11). doi:10.1109/MRA.2006.250573
"""

from __future__ import annotations

import numpy as np

from eyehand.vision.camera import PinholeCamera

INTERACTIONS = ("current", "desired", "mean")


def point_features(camera: PinholeCamera, uv) -> np.ndarray:
    """Stacked normalised features ``s`` ``(2N,)`` from pixel coordinates ``uv`` ``(N, 2)``.

    Lens distortion, if the camera has any, is removed through the intrinsics.
    """
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise ValueError(f"uv must have shape (N, 2), got {uv.shape}")
    if camera.has_distortion:
        return camera.normalized_from_pixels(uv).reshape(-1)
    # The ideal-lens case inline: this runs once per servo iteration.
    return ((uv - (camera.cx, camera.cy)) / (camera.fx, camera.fy)).reshape(-1)


def features_from_points(c_P) -> tuple[np.ndarray, np.ndarray]:
    """Exact features ``s`` ``(2N,)`` and depths ``Z`` ``(N,)`` of camera-frame points ``(N, 3)``."""
    c_P = np.asarray(c_P, dtype=float)
    Z = c_P[:, 2]
    return (c_P[:, :2] / Z[:, None]).reshape(-1), Z


def interaction_matrix(s, Z) -> np.ndarray:
    """Stacked point interaction matrix ``L`` ``(2N, 6)``.

    Parameters
    ----------
    s : (2N,) array
        Normalised point features ``[x1, y1, ...]``.
    Z : float or (N,) array
        Depth of each point along the optical axis, metres (> 0).

    Notes
    -----
    For one point, ``L = [[-1/Z, 0, x/Z, x y, -(1 + x²), y],
    [0, -1/Z, y/Z, 1 + y², -x y, -x]]`` (Chaumette & Hutchinson 2006, eq. 11).
    """
    s = np.asarray(s, dtype=float)
    x, y = s[0::2], s[1::2]
    iz = 1.0 / np.broadcast_to(np.asarray(Z, dtype=float), x.shape)
    xy = x * y
    zero = np.zeros_like(x)
    # rows of the (12, N) array are the 12 entries of each point's 2×6 block
    return np.array([-iz, zero, x * iz, xy, -1.0 - x * x, y,
                     zero, -iz, y * iz, 1.0 + y * y, -xy, -x]).T.reshape(-1, 6)


def estimate_interaction(kind: str, s, Z, s_star, Z_star) -> np.ndarray:
    """The interaction-matrix estimate ``L̂`` used by the IBVS law.

    Parameters
    ----------
    kind : {'current', 'desired', 'mean'}
        ``current``: ``L(s, Z)`` with measured or estimated depths; ``desired``:
        ``L(s*, Z*)``, constant; ``mean``: ``½ (L(s, Z) + L(s*, Z*))``.
    s, Z : current features ``(2N,)`` and depths (scalar or ``(N,)``).
    s_star, Z_star : desired features and depths.
    """
    if kind == "current":
        return interaction_matrix(s, Z)
    if kind == "desired":
        return interaction_matrix(s_star, Z_star)
    if kind == "mean":
        return 0.5 * (interaction_matrix(s, Z) + interaction_matrix(s_star, Z_star))
    raise ValueError(f"interaction must be one of {INTERACTIONS}, got {kind!r}")

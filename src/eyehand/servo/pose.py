"""The pose of a square tile from its four image corners (OpenCV's IPPE solvers).

The tile frame ``o`` has its origin at the tile centre, x to the right and y down the
tile as printed (the image directions when the camera faces it upright), z into the wall.
Corners are ordered top-left, top-right, bottom-right, bottom-left, the order of
:func:`eyehand.vision.corners.detect_quad_corners`. A camera facing the tile upright
sees it with ``c_R_o = I``.

References
----------
T. Collins, A. Bartoli, "Infinitesimal Plane-Based Pose Estimation", IJCV 109, 2014.
doi:10.1007/s11263-014-0725-5
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from eyehand.servo.features import features_from_points, interaction_matrix, point_features
from eyehand.servo.laws import pinv_apply
from eyehand.servo.se3 import exp_twist, inv_pose
from eyehand.vision.camera import PinholeCamera

# IPPE_SQUARE's required object-point order is (−,+), (+,+), (+,−), (−,−) in a frame o'
# with y up and z out of the wall: our frame turned by 180° about x.


def square_corners(side: float) -> np.ndarray:
    """Corners ``(4, 3)`` of a square tile of ``side`` metres in its own frame, TL, TR, BR, BL."""
    h = 0.5 * float(side)
    return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])


def refine_pose(c_T_o, o_P, s_meas, iterations: int = 1) -> np.ndarray:
    """Gauss–Newton refinement of ``c_T_o`` on the reprojection error in normalised coordinates.

    Each step is one iteration of virtual visual servoing: the camera twist ``v = −L⁺ r``
    that cancels the residual ``r = s(c_T_o) − s_meas`` to first order, applied as
    ``c_T_o ← exp(v)⁻¹ c_T_o``. The convergence is quadratic, so one step takes the
    planar solvers' error near fronto-parallel views (about 1e-5, where their two
    solutions merge) to below 1e-9.
    """
    T = np.array(c_T_o, dtype=float)
    for _ in range(iterations):
        s, Z = features_from_points(o_P @ T[:3, :3].T + T[:3, 3])
        r = s - s_meas
        v = -pinv_apply(interaction_matrix(s, Z), r)
        T = inv_pose(exp_twist(v)) @ T
    return T


_OBJECT_POINTS: dict = {}


def _object_points(side: float):
    """Tile corners in our frame and in IPPE_SQUARE's (cached: the loop calls this often)."""
    pts = _OBJECT_POINTS.get(side)
    if pts is None:
        ours = square_corners(side)
        pts = _OBJECT_POINTS[side] = (ours, ours * [1.0, -1.0, -1.0])
    return pts


def tile_pose_from_corners(camera: PinholeCamera, uv, side: float, method: str = "ippe_square",
                           refine: int = 0) -> np.ndarray:
    """``c_T_o`` of a square tile from its 4 corner pixels.

    Parameters
    ----------
    camera : PinholeCamera
    uv : (4, 2) array
        Corner pixels, TL, TR, BR, BL.
    side : float
        Side length of the tile, metres.
    method : {'ippe_square', 'ippe'}
        OpenCV's ``SOLVEPNP_IPPE_SQUARE`` (square targets) or ``SOLVEPNP_IPPE`` (any
        planar target). Should it return a non-finite pose (both do for some exactly
        fronto-parallel views) ``SOLVEPNP_ITERATIVE`` is used instead.
    refine : int
        Gauss–Newton steps of :func:`refine_pose` after the closed-form solver. Near
        fronto-parallel views the closed-form pose is only good to about 1e-5 (m, rad);
        one step makes it good to 1e-10.

    Returns
    -------
    c_T_o : (4, 4) array
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    if uv.shape != (4, 2):
        raise ValueError(f"uv must have shape (4, 2), got {uv.shape}")
    if not side > 0:
        raise ValueError(f"side must be positive, got {side}")
    ours, ippe_square = _object_points(float(side))
    if method == "ippe_square":
        obj, flag = ippe_square, cv2.SOLVEPNP_IPPE_SQUARE
    elif method == "ippe":
        obj, flag = ours, cv2.SOLVEPNP_IPPE
    else:
        raise ValueError(f"method must be 'ippe_square' or 'ippe', got {method!r}")
    dist = np.asarray(camera.dist) if camera.has_distortion else None
    ok, rvec, tvec = cv2.solvePnP(obj, uv, camera.K, dist, flags=flag)
    if not (ok and math.isfinite(float(rvec.sum() + tvec.sum()))):
        # Both IPPE solvers return NaN for some exactly fronto-parallel, axis-aligned
        # views (a square root of a rounding-negative number); Levenberg–Marquardt from
        # OpenCV's homography initialisation has no such case.
        ok, rvec, tvec = cv2.solvePnP(ours, uv, camera.K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not (ok and math.isfinite(float(rvec.sum() + tvec.sum()))):
            raise ValueError("solvePnP found no pose for these corners")
        method = "ippe"
    c_T_o = np.eye(4)
    c_T_o[:3, :3] = cv2.Rodrigues(rvec)[0]
    c_T_o[:3, 3] = tvec[:, 0]
    if method == "ippe_square":
        c_T_o[:3, 1:3] *= -1.0  # c_T_o = c_T_o' · o'_T_o with o'_T_o = diag(1, −1, −1, 1)
    if refine:
        c_T_o = refine_pose(c_T_o, ours, point_features(camera, uv), refine)
    return c_T_o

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

import cv2
import numpy as np

from eyehand.vision.camera import PinholeCamera

# IPPE_SQUARE's required object-point order is (−,+), (+,+), (+,−), (−,−) in a frame with
# y up and z out of the wall: our frame turned by 180° about x. This maps its pose to ours.
_O_IPPE_T_O = np.diag([1.0, -1.0, -1.0, 1.0])


def square_corners(side: float) -> np.ndarray:
    """Corners ``(4, 3)`` of a square tile of ``side`` metres in its own frame, TL, TR, BR, BL."""
    h = 0.5 * float(side)
    return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])


def tile_pose_from_corners(camera: PinholeCamera, uv, side: float, method: str = "ippe_square") -> np.ndarray:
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
        planar target).

    Returns
    -------
    c_T_o : (4, 4) array
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    if uv.shape != (4, 2):
        raise ValueError(f"uv must have shape (4, 2), got {uv.shape}")
    if not side > 0:
        raise ValueError(f"side must be positive, got {side}")
    dist = np.asarray(camera.dist) if camera.has_distortion else None
    if method == "ippe_square":
        obj = square_corners(side) @ np.diag([1.0, -1.0, -1.0])
        flag = cv2.SOLVEPNP_IPPE_SQUARE
    elif method == "ippe":
        obj = square_corners(side)
        flag = cv2.SOLVEPNP_IPPE
    else:
        raise ValueError(f"method must be 'ippe_square' or 'ippe', got {method!r}")
    ok, rvec, tvec = cv2.solvePnP(obj, uv, camera.K, dist, flags=flag)
    if not ok:
        raise ValueError("solvePnP found no pose for these corners")
    c_T_o = np.eye(4)
    c_T_o[:3, :3] = cv2.Rodrigues(rvec)[0]
    c_T_o[:3, 3] = tvec.ravel()
    return c_T_o @ _O_IPPE_T_O if method == "ippe_square" else c_T_o

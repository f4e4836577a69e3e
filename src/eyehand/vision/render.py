"""Fast rendering of a planar textured wall: one homography warp per view.

The wall frame ``w`` has the texture in its plane z = 0: texture pixel ``(u, v)`` (column,
row, pixel centres at integers) lies at wall point ``(u * s, v * s, 0)`` metres, where ``s``
is ``metres_per_pixel``. A camera at pose ``c_T_w`` (wall frame into camera frame) sees the
texture through ``H = K [r1 r2 t] diag(s, s, 1)``.
"""

from __future__ import annotations

import cv2
import numpy as np

from eyehand.vision.camera import PinholeCamera


def wall_to_image_homography(camera: PinholeCamera, c_T_w, metres_per_pixel: float) -> np.ndarray:
    """The 3×3 homography from texture pixels to ideal (undistorted) image pixels.

    Parameters
    ----------
    camera : PinholeCamera
    c_T_w : (4, 4) array
        Pose of the wall frame in the camera frame.
    metres_per_pixel : float
        Size of one texture pixel on the wall.
    """
    c_T_w = np.asarray(c_T_w, dtype=float)
    if c_T_w.shape != (4, 4):
        raise ValueError(f"c_T_w must be a 4x4 pose, got shape {c_T_w.shape}")
    s = float(metres_per_pixel)
    M = np.column_stack([c_T_w[:3, 0] * s, c_T_w[:3, 1] * s, c_T_w[:3, 3]])
    H = camera.K @ M
    return H / H[2, 2]


def render_plane(
    texture: np.ndarray,
    camera: PinholeCamera,
    c_T_w,
    metres_per_pixel: float,
    *,
    background=0,
    supersample: int = 1,
) -> np.ndarray:
    """Render the camera's view of a planar texture.

    Parameters
    ----------
    texture : (M, N) or (M, N, 3) uint8 ndarray
        The wall's appearance, BGR if colour.
    camera : PinholeCamera
        Lens distortion, if any, is applied in the same single remap.
    c_T_w : (4, 4) array
        Pose of the wall frame in the camera frame.
    metres_per_pixel : float
        Size of one texture pixel on the wall.
    background : int or tuple
        Value for image pixels that see no texture.
    supersample : int
        Render at this many times the resolution, then average down (anti-aliasing when
        the texture is finer than the image).

    Returns
    -------
    image : (camera.height, camera.width[, 3]) uint8 ndarray
    """
    texture = np.asarray(texture)
    if texture.ndim not in (2, 3):
        raise ValueError(f"texture must be (M, N) or (M, N, 3), got shape {texture.shape}")
    cam = camera.scaled(supersample) if supersample != 1 else camera
    H = wall_to_image_homography(cam, c_T_w, metres_per_pixel)
    size = (cam.width, cam.height)
    border = dict(borderMode=cv2.BORDER_CONSTANT, borderValue=background)
    if cam.has_distortion:
        # For every distorted output pixel find the ideal pixel it came from, then the
        # texture pixel: one remap does warp and distortion together.
        u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
        xy = cam.normalized_from_pixels(np.stack([u.ravel(), v.ravel()], axis=1))
        ideal = np.concatenate([xy, np.ones((len(xy), 1))], axis=1) @ cam.K.T
        tex = ideal @ np.linalg.inv(H).T
        tex = (tex[:, :2] / tex[:, 2:]).astype(np.float32).reshape(cam.height, cam.width, 2)
        image = cv2.remap(texture, tex[..., 0], tex[..., 1], cv2.INTER_LINEAR, **border)
    else:
        image = cv2.warpPerspective(texture, H, size, flags=cv2.INTER_LINEAR, **border)
    if supersample != 1:
        image = cv2.resize(image, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    return image

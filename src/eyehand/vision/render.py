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

    Returns
    -------
    H : (3, 3) ndarray
        Normalised so that ``H[2, 2] = 1``, unless the texture origin lies in the camera's
        principal plane (depth 0), where it is scaled to unit max-abs entry instead.
    """
    c_T_w = np.asarray(c_T_w, dtype=float)
    if c_T_w.shape != (4, 4):
        raise ValueError(f"c_T_w must be a 4x4 pose, got shape {c_T_w.shape}")
    s = float(metres_per_pixel)
    M = np.column_stack([c_T_w[:3, 0] * s, c_T_w[:3, 1] * s, c_T_w[:3, 3]])
    H = camera.K @ M
    # H[2, 2] is the depth of the texture origin; it is 0 when that corner lies in the
    # camera's principal plane (a grazing view), where dividing by it would give inf.
    scale = H[2, 2] if abs(H[2, 2]) > 1e-12 * np.abs(H).max() else np.abs(H).max()
    return H / scale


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
        Pixels whose ray meets the wall plane behind the camera show `background` (a
        homography alone would draw that part of the plane too).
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
    _blank_behind_camera(image, cam, c_T_w, background, xy if cam.has_distortion else None)
    if supersample != 1:
        image = cv2.resize(image, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    return image


def _blank_behind_camera(image, cam: PinholeCamera, c_T_w, background, xy=None) -> None:
    """Set to `background` the pixels whose viewing ray meets the wall plane behind the camera.

    With n the wall normal and t the wall origin in the camera frame, the ray through
    normalised point d = (x, y, 1) meets the plane at depth (n . t) / (n . d): in front
    exactly when n . d has the sign of n . t. For an ideal lens n . d is linear in the
    pixel, so the visible part is a half-plane bounded by the wall's horizon line.
    """
    c_T_w = np.asarray(c_T_w, dtype=float)
    n = c_T_w[:3, 2]
    side = float(n @ c_T_w[:3, 3])
    if xy is None:
        a = n @ np.linalg.inv(cam.K)  # n . (K^-1 [u, v, 1])
        corners = np.array([[0, 0, 1], [cam.width - 1, 0, 1], [0, cam.height - 1, 1], [cam.width - 1, cam.height - 1, 1]])
        if side != 0 and np.all((corners @ a) * side > 0):
            return  # the whole frame looks at the front of the plane: nothing to blank
        u = np.arange(cam.width, dtype=float)
        v = np.arange(cam.height, dtype=float)
        facing = np.add.outer(a[1] * v, a[0] * u) + a[2]
    else:
        facing = (xy @ n[:2] + n[2]).reshape(cam.height, cam.width)
    behind = ~(facing * side > 0)
    if behind.any():
        image[behind] = background

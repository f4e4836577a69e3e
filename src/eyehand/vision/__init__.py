"""eyehand.vision: the shared detector stack, pure functions on numpy arrays.

Images are ``(H, W)`` uint8 gray or ``(H, W, 3)`` uint8 BGR (OpenCV order). See docs/vision.md.
"""

from eyehand.vision.camera import PinholeCamera
from eyehand.vision.io import ImageError, decode_image, load_image
from eyehand.vision.render import render_plane, wall_to_image_homography

__all__ = [
    "ImageError",
    "PinholeCamera",
    "decode_image",
    "load_image",
    "render_plane",
    "wall_to_image_homography",
]

"""eyehand.vision: the shared detector stack, pure functions on numpy arrays.

Images are ``(H, W)`` uint8 gray or ``(H, W, 3)`` uint8 BGR (OpenCV order). See docs/vision.md.
"""

from eyehand.vision.blobs import Blob, color_blobs, find_blobs, hsv_mask
from eyehand.vision.camera import PinholeCamera
from eyehand.vision.color import check_image, to_bgr, to_gray
from eyehand.vision.edges import (
    EDGE_METHODS,
    canny,
    canny_thresholds,
    detect_edges,
    laplacian_of_gaussian,
    prewitt,
    sobel,
)
from eyehand.vision.hough import hough_circles, hough_lines, hough_lines_p
from eyehand.vision.io import ImageError, decode_image, load_image
from eyehand.vision.metrics import mse, psnr
from eyehand.vision.morphology import (
    black_tophat,
    closing,
    dilation,
    disk,
    erosion,
    fill_holes,
    opening,
    remove_small_objects,
    skeletonize,
    white_tophat,
)
from eyehand.vision.render import render_plane, wall_to_image_homography

__all__ = [
    "black_tophat",
    "Blob",
    "canny",
    "canny_thresholds",
    "check_image",
    "closing",
    "color_blobs",
    "decode_image",
    "detect_edges",
    "dilation",
    "disk",
    "EDGE_METHODS",
    "erosion",
    "fill_holes",
    "find_blobs",
    "hough_circles",
    "hough_lines",
    "hough_lines_p",
    "hsv_mask",
    "ImageError",
    "laplacian_of_gaussian",
    "load_image",
    "mse",
    "opening",
    "PinholeCamera",
    "prewitt",
    "psnr",
    "remove_small_objects",
    "render_plane",
    "skeletonize",
    "sobel",
    "to_bgr",
    "to_gray",
    "wall_to_image_homography",
    "white_tophat",
]

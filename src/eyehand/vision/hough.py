"""Hough transforms for lines and circles: thin wrappers on OpenCV that always return a
clean float array, ``(0, k)`` when nothing is found (never None, never OpenCV's nested
``(N, 1, k)`` layout)."""

from __future__ import annotations

import cv2
import numpy as np

from eyehand.vision.color import check_image

__all__ = ["hough_lines", "hough_lines_p", "hough_circles", "CIRCLE_METHODS"]

CIRCLE_METHODS = {"gradient": cv2.HOUGH_GRADIENT, "gradient_alt": cv2.HOUGH_GRADIENT_ALT}


def _edges(edges) -> np.ndarray:
    return check_image(edges, "edges", ndim=2, dtype=(np.uint8, np.bool_)).astype(np.uint8, copy=False)


def _clean(found, k: int) -> np.ndarray:
    if found is None or len(found) == 0:
        return np.zeros((0, k), np.float64)
    found = np.asarray(found, np.float64)
    return found.reshape(-1, found.shape[-1])[:, :k]  # some builds add a votes column


def _check_resolution(rho, theta):
    if not (rho > 0 and theta > 0):
        raise ValueError(f"rho and theta resolutions must be positive, got rho={rho}, theta={theta}")


def hough_lines(
    edges,
    rho: float = 1.0,
    theta: float = np.pi / 180,
    threshold: int = 100,
    *,
    min_theta: float = 0.0,
    max_theta: float = np.pi,
    votes: bool = False,
) -> np.ndarray:
    """Standard Hough transform for straight lines (``cv2.HoughLines``).

    Parameters
    ----------
    edges : (H, W) uint8 or bool ndarray
        Binary edge map; nonzero pixels vote.
    rho : float
        Distance resolution of the accumulator in pixels.
    theta : float
        Angle resolution in radians.
    threshold : int
        Minimum number of votes (accumulator value strictly above it).
    min_theta, max_theta : float
        Range of line-normal angles searched, radians within ``[0, pi]``.
    votes : bool
        Append each line's accumulator value as a third column.

    Returns
    -------
    lines : (N, 2) float64 ndarray
        ``[rho, theta]`` of the lines ``x cos(theta) + y sin(theta) = rho`` (pixel
        coordinates, origin at the top-left pixel centre; rho may be negative, theta in
        ``[0, pi)``), strongest first. ``(N, 3)`` with `votes`.

    References
    ----------
    .. [1] R. O. Duda and P. E. Hart, "Use of the Hough transformation to detect lines and
       curves in pictures", Comm. ACM 15(1), 1972. doi:10.1145/361237.361242
    """
    edges = _edges(edges)
    _check_resolution(rho, theta)
    if not 0 <= min_theta <= max_theta <= np.pi:
        raise ValueError(f"need 0 <= min_theta <= max_theta <= pi, got {min_theta}, {max_theta}")
    args = (edges, float(rho), float(theta), int(threshold))
    kw = dict(srn=0, stn=0, min_theta=float(min_theta), max_theta=float(max_theta))
    if votes:
        return _clean(cv2.HoughLinesWithAccumulator(*args, **kw), 3)
    return _clean(cv2.HoughLines(*args, **kw), 2)


def hough_lines_p(
    edges,
    rho: float = 1.0,
    theta: float = np.pi / 180,
    threshold: int = 50,
    min_line_length: float = 0.0,
    max_line_gap: float = 0.0,
) -> np.ndarray:
    """Probabilistic Hough transform for line segments (``cv2.HoughLinesP``).

    Parameters
    ----------
    edges : (H, W) uint8 or bool ndarray
        Binary edge map.
    rho, theta, threshold
        As for :func:`hough_lines`.
    min_line_length : float
        Shorter segments are dropped (pixels).
    max_line_gap : float
        Largest gap between points joined into one segment (pixels).

    Returns
    -------
    segments : (N, 4) float64 ndarray
        ``[x1, y1, x2, y2]`` end points in pixels.

    References
    ----------
    .. [1] J. Matas, C. Galambos and J. Kittler, "Robust detection of lines using the
       progressive probabilistic Hough transform", CVIU 78(1), 2000.
       doi:10.1006/cviu.1999.0831
    """
    edges = _edges(edges)
    _check_resolution(rho, theta)
    found = cv2.HoughLinesP(
        edges, float(rho), float(theta), int(threshold),
        minLineLength=float(min_line_length), maxLineGap=float(max_line_gap),
    )
    return _clean(found, 4)


def hough_circles(
    gray,
    dp: float = 1.0,
    min_dist: float | None = None,
    param1: float = 100.0,
    param2: float = 30.0,
    min_radius: int = 0,
    max_radius: int = 0,
    *,
    method: str = "gradient",
) -> np.ndarray:
    """Hough gradient transform for circles (``cv2.HoughCircles``).

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
        A gray image (not an edge map: the method runs Canny itself); smoothing it first
        (e.g. ``cv2.GaussianBlur``) removes false circles.
    dp : float
        Inverse accumulator resolution (2: half the image resolution).
    min_dist : float, optional
        Minimum distance between centres; ``min(H, W) / 8`` if None.
    param1 : float
        Upper Canny threshold.
    param2 : float
        ``"gradient"``: accumulator threshold (smaller finds more circles);
        ``"gradient_alt"``: circle perfectness in (0, 1].
    min_radius, max_radius : int
        Radius range in pixels; ``max_radius <= 0`` means up to the image size.
    method : {"gradient", "gradient_alt"}

    Returns
    -------
    circles : (N, 3) float64 ndarray
        ``[x, y, r]`` centres and radii in pixels, strongest first.
    """
    gray = check_image(gray, "gray", ndim=2, dtype=np.uint8)
    if method not in CIRCLE_METHODS:
        raise ValueError(f"method must be one of {tuple(CIRCLE_METHODS)}, got {method!r}")
    if not dp > 0:
        raise ValueError(f"dp must be positive, got {dp}")
    if min_dist is None:
        min_dist = min(gray.shape) / 8.0
    if not min_dist > 0:
        raise ValueError(f"min_dist must be positive, got {min_dist}")
    found = cv2.HoughCircles(
        gray, CIRCLE_METHODS[method], float(dp), float(min_dist),
        param1=float(param1), param2=float(param2), minRadius=int(min_radius), maxRadius=int(max_radius),
    )
    return _clean(found, 3)

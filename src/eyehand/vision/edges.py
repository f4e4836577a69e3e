"""Edge detectors on gray images: Canny with automatic thresholds, Sobel, Prewitt and the
Laplacian of Gaussian, and :func:`detect_edges` to pick one by name.

Gradient magnitudes are normalised to gray levels per pixel: a ramp rising by ``s`` levels
per pixel has magnitude ``s`` in its interior, whichever operator computed it.
"""

from __future__ import annotations

import cv2
import numpy as np

from eyehand.vision.color import check_image

__all__ = [
    "EDGE_METHODS",
    "canny",
    "canny_thresholds",
    "detect_edges",
    "laplacian_of_gaussian",
    "prewitt",
    "sobel",
]

EDGE_METHODS = ("canny", "sobel", "prewitt", "log")

# Prewitt: central difference [-1, 0, 1] (gain 2) times box smoothing [1, 1, 1] (gain 3).
_PREWITT_X = np.array([[-1, 0, 1], [-1, 0, 1], [-1, 0, 1]], np.float32) / 6.0
_GRAY_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)
# float32 filtering of a flat image leaves magnitudes around 1e-6 rather than 0; anything
# below this (gray levels per pixel) is rounding, never an edge.
_FLOOR = 1e-3


def _gray(image, name="gray", dtype=_GRAY_DTYPES) -> np.ndarray:
    try:
        return check_image(image, name, ndim=2, dtype=dtype)
    except ValueError as err:
        raise ValueError(f"{err} (convert colour images with eyehand.vision.to_gray)") from None


def canny_thresholds(gray, sigma: float = 0.33) -> tuple[float, float]:
    """Automatic Canny thresholds from the median gray level ``m``.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    sigma : float
        Relative spread around the median.

    Returns
    -------
    low, high : float
        ``max(0, (1 - sigma) m)`` and ``min(255, (1 + sigma) m)``.

    References
    ----------
    .. [1] A. Rosebrock, "Zero-parameter, automatic Canny edge detection with Python and
       OpenCV", PyImageSearch, 2015.
    """
    gray = _gray(gray, dtype=np.uint8)
    if not 0 <= sigma <= 1:
        raise ValueError(f"sigma must be in [0, 1], got {sigma}")
    m = float(np.median(gray))
    return max(0.0, (1.0 - sigma) * m), min(255.0, (1.0 + sigma) * m)


def canny(
    gray,
    low: float | None = None,
    high: float | None = None,
    sigma: float = 0.33,
    aperture_size: int = 3,
    l2_gradient: bool = True,
    *,
    blur: float = 0.0,
) -> np.ndarray:
    """Canny edges (``cv2.Canny``), with thresholds from the median when not given.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    low, high : float, optional
        Hysteresis thresholds on the gradient magnitude (OpenCV units for the chosen
        aperture). Each one left as None comes from :func:`canny_thresholds`.
    sigma : float
        Spread for the automatic thresholds.
    aperture_size : {3, 5, 7}
        Sobel aperture.
    l2_gradient : bool
        Use the Euclidean gradient norm rather than ``|gx| + |gy|``.
    blur : float
        Gaussian pre-smoothing sigma in pixels (0: none).

    Returns
    -------
    edges : (H, W) uint8 ndarray
        255 on edge pixels, 0 elsewhere.

    References
    ----------
    .. [1] J. Canny, "A computational approach to edge detection", IEEE TPAMI 8(6), 1986.
       doi:10.1109/TPAMI.1986.4767851
    """
    gray = _gray(gray, dtype=np.uint8)
    if aperture_size not in (3, 5, 7):
        raise ValueError(f"aperture_size must be 3, 5 or 7, got {aperture_size}")
    if blur > 0:
        gray = cv2.GaussianBlur(gray, (0, 0), blur)
    if low is None or high is None:
        auto_low, auto_high = canny_thresholds(gray, sigma)
        low = auto_low if low is None else low
        high = auto_high if high is None else high
    if low > high:
        raise ValueError(f"low threshold {low} is above high threshold {high}")
    return cv2.Canny(gray, float(low), float(high), apertureSize=aperture_size, L2gradient=l2_gradient)


def _gradient(gray, kernel_x: np.ndarray) -> np.ndarray:
    img = _gray(gray).astype(np.float32, copy=False)
    gx = cv2.filter2D(img, cv2.CV_32F, kernel_x)
    gy = cv2.filter2D(img, cv2.CV_32F, kernel_x.T)
    return cv2.magnitude(gx, gy)


def sobel(gray) -> np.ndarray:
    """Sobel gradient magnitude.

    Parameters
    ----------
    gray : (H, W) uint8, uint16, float32 or float64 ndarray

    Returns
    -------
    magnitude : (H, W) float32 ndarray
        ``sqrt(gx^2 + gy^2)`` in gray levels per pixel (the 3x3 kernels are divided by
        their gain 8). Borders reflect (``BORDER_REFLECT_101``).
        ``skimage.filters.sobel`` equals this times ``sqrt(2)``.
    """
    return _gradient(gray, np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], np.float32) / 8.0)


def prewitt(gray) -> np.ndarray:
    """Prewitt gradient magnitude.

    Parameters
    ----------
    gray : (H, W) uint8, uint16, float32 or float64 ndarray

    Returns
    -------
    magnitude : (H, W) float32 ndarray
        In gray levels per pixel (kernels divided by their gain 6).
        ``skimage.filters.prewitt`` equals this times ``sqrt(2)``.
    """
    return _gradient(gray, _PREWITT_X)


def laplacian_of_gaussian(gray, sigma: float = 2.0) -> np.ndarray:
    """Laplacian of Gaussian response ``∇²(G_sigma * I)``.

    Parameters
    ----------
    gray : (H, W) uint8, uint16, float32 or float64 ndarray
    sigma : float
        Gaussian scale in pixels.

    Returns
    -------
    response : (H, W) float32 ndarray
        Negative inside bright blobs and on the bright side of an edge, positive on the
        dark side; edges are its zero crossings. Not scale-normalised (multiply by
        ``sigma**2`` to compare scales). Agrees with ``scipy.ndimage.gaussian_laplace``
        up to discretisation.

    References
    ----------
    .. [1] D. Marr and E. Hildreth, "Theory of edge detection", Proc. R. Soc. Lond. B 207,
       1980. doi:10.1098/rspb.1980.0020
    """
    if not sigma > 0:
        raise ValueError(f"sigma must be positive, got {sigma}")
    img = _gray(gray).astype(np.float32, copy=False)
    ksize = 2 * int(np.ceil(4.0 * sigma)) + 1  # +-4 sigma: the truncated tail is < 1e-4
    smooth = cv2.GaussianBlur(img, (ksize, ksize), sigma)
    return cv2.Laplacian(smooth, cv2.CV_32F, ksize=1)


def _otsu(values: np.ndarray) -> float:
    """Otsu's threshold of non-negative float values (256-bin histogram)."""
    top = float(values.max()) if values.size else 0.0
    if top <= _FLOOR:
        return np.inf
    scaled = np.clip(values * (255.0 / top), 0, 255).astype(np.uint8).reshape(-1, 1)
    t, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    return float(t) * top / 255.0


def _zero_crossings(response: np.ndarray, strength: float | None) -> np.ndarray:
    """Pixels where the response changes sign towards the right or lower neighbour with a
    jump of at least `strength` (Otsu over all crossing jumps if None)."""
    r = response
    jumps = []
    for a, b in ((r[:, :-1], r[:, 1:]), (r[:-1, :], r[1:, :])):
        crossing = (a > 0) != (b > 0)
        jumps.append(np.where(crossing, np.abs(a - b), 0.0))
    if strength is None:
        candidates = np.concatenate([j[j > 0] for j in jumps])
        strength = _otsu(candidates)
    strength = max(strength, _FLOOR)
    out = np.zeros(r.shape, bool)
    horizontal, vertical = jumps
    # Mark the side with the smaller |response|: the one nearer to the true zero.
    pick_left = np.abs(r[:, :-1]) <= np.abs(r[:, 1:])
    strong = horizontal >= strength
    out[:, :-1] |= strong & pick_left
    out[:, 1:] |= strong & ~pick_left
    pick_top = np.abs(r[:-1, :]) <= np.abs(r[1:, :])
    strong = vertical >= strength
    out[:-1, :] |= strong & pick_top
    out[1:, :] |= strong & ~pick_top
    return out


def detect_edges(gray, method: str = "canny", **kw) -> np.ndarray:
    """Binary edge map from the named detector.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    method : {"canny", "sobel", "prewitt", "log"}
        ``canny``: :func:`canny` with `kw`. ``sobel``/``prewitt``: the gradient magnitude
        above ``threshold`` (gray levels per pixel; Otsu's threshold of the magnitude if
        not given); edges are a few pixels thick. ``log``: zero crossings of
        :func:`laplacian_of_gaussian` (``sigma``, default 2) whose jump across the crossing
        is at least ``strength`` (Otsu's threshold of all crossing jumps if not given).
    **kw
        Options of the chosen method.

    Returns
    -------
    edges : (H, W) uint8 ndarray
        255 on edge pixels, 0 elsewhere.
    """
    if method not in EDGE_METHODS:
        raise ValueError(f"method must be one of {EDGE_METHODS}, got {method!r}")
    if method == "canny":
        return canny(gray, **kw)
    gray = _gray(gray)
    if method == "log":
        strength = kw.pop("strength", None)
        response = laplacian_of_gaussian(gray, **kw)
        mask = _zero_crossings(response, strength)
    else:
        threshold = kw.pop("threshold", None)
        if kw:
            raise TypeError(f"detect_edges(method={method!r}) got unexpected options {sorted(kw)}")
        magnitude = sobel(gray) if method == "sobel" else prewitt(gray)
        if threshold is None:
            threshold = _otsu(magnitude)
        mask = magnitude > max(threshold, _FLOOR)
    return mask.astype(np.uint8) * 255

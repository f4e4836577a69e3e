"""Colour blobs: an HSV threshold mask and its connected regions as :class:`Blob` records.

The juggler's ball tracker runs this on every frame, so everything is one OpenCV call per
step (colour conversion, ``inRange``, ``findContours``) plus a few per-contour calls; no
Python loop touches pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from eyehand.vision.color import check_image

__all__ = ["Blob", "hsv_mask", "find_blobs", "color_blobs"]


@dataclass(frozen=True)
class Blob:
    """One connected region of a binary mask (its outer contour; holes are filled).

    Attributes
    ----------
    centre : (float, float)
        ``(x, y)`` centroid of the region bounded by the outer contour, pixels.
    radius : float
        Equivalent-area radius ``sqrt(area / pi)``, pixels.
    enclosing_radius : float
        Radius of the minimum enclosing circle of the contour's pixel centres, pixels.
    area : float
        Pixels inside and on the outer contour (holes included), pixels².
    bbox : (int, int, int, int)
        ``(x, y, w, h)`` bounding box in pixels.
    circularity : float
        ``4 pi A / P^2`` with ``A`` the contour polygon's area and ``P`` its length
        (``cv2.arcLength``): 1 for a continuous circle, about 0.87 for a digital disk of
        radius 20, pi/4 for a square, 0 for a one-pixel-wide line.
    perimeter : float
        ``P``, pixels.
    """

    centre: tuple[float, float]
    radius: float
    enclosing_radius: float
    area: float
    bbox: tuple[int, int, int, int]
    circularity: float
    perimeter: float

    def to_dict(self) -> dict:
        return {
            "centre": [float(self.centre[0]), float(self.centre[1])],
            "radius": float(self.radius),
            "enclosing_radius": float(self.enclosing_radius),
            "area": float(self.area),
            "bbox": [int(v) for v in self.bbox],
            "circularity": float(self.circularity),
            "perimeter": float(self.perimeter),
        }


def hsv_mask(bgr, lower, upper, *, hsv=None) -> np.ndarray:
    """Pixels whose HSV colour lies in ``[lower, upper]``.

    Parameters
    ----------
    bgr : (H, W, 3) uint8 ndarray
        BGR image.
    lower, upper : sequence of 3 numbers
        Inclusive ``(h, s, v)`` bounds in OpenCV units: hue 0-179 (degrees / 2), saturation
        and value 0-255. When ``lower[0] > upper[0]`` the hue range wraps around red:
        ``h >= lower[0] or h <= upper[0]``.
    hsv : (H, W, 3) uint8 ndarray, optional
        The image already converted with ``cv2.COLOR_BGR2HSV``; saves the conversion when
        several colours are thresholded in one frame (`bgr` is then only checked).

    Returns
    -------
    mask : (H, W) uint8 ndarray
        255 inside the range, 0 outside.
    """
    bgr = check_image(bgr, "bgr", ndim=3, channels=(3,), dtype=np.uint8)
    lo, hi = _hsv_bound(lower, "lower"), _hsv_bound(upper, "upper")
    if hsv is None:
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    elif np.shape(hsv) != bgr.shape:
        raise ValueError(f"hsv must have the shape of bgr {bgr.shape}, got {np.shape(hsv)}")
    for i, what in ((1, "saturation"), (2, "value")):
        if lo[i] > hi[i]:
            raise ValueError(f"lower {what} {lo[i]} is above upper {what} {hi[i]}")
    if lo[0] <= hi[0]:
        return cv2.inRange(hsv, lo, hi)
    first = cv2.inRange(hsv, lo, (179, hi[1], hi[2]))
    return cv2.bitwise_or(first, cv2.inRange(hsv, (0, lo[1], lo[2]), hi), dst=first)


def _hsv_bound(bound, name) -> tuple[int, int, int]:
    try:
        h, s, v = (float(x) for x in bound)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 numbers (h, s, v), got {bound!r}") from None
    if not (0 <= h <= 179 and 0 <= s <= 255 and 0 <= v <= 255):  # also rejects NaN
        raise ValueError(f"{name} must have h in 0-179 and s, v in 0-255 (OpenCV units), got {bound!r}")
    return int(round(h)), int(round(s)), int(round(v))


def find_blobs(mask, min_area: float = 1.0, max_area: float = math.inf, min_circularity: float = 0.0) -> list[Blob]:
    """Connected regions of a binary mask, largest first.

    Parameters
    ----------
    mask : (H, W) uint8 or bool ndarray
        Nonzero pixels are foreground (8-connected).
    min_area, max_area : float
        Keep blobs with ``min_area <= area <= max_area`` (pixels, holes included).
    min_circularity : float
        Keep blobs at least this circular (see :class:`Blob`).

    Returns
    -------
    blobs : list of Blob
        Sorted by area, descending.
    """
    mask = check_image(mask, "mask", ndim=2, dtype=(np.uint8, np.bool_))
    if mask.dtype == np.bool_:
        mask = mask.view(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    blobs = []
    for c in contours:
        polygon = cv2.contourArea(c)
        # Pick's theorem: the contour runs through the centres of the boundary pixels, so
        # pixels = polygon area + (boundary steps) / 2 + 1; exact for 8-connected traces,
        # including one-pixel-wide spurs that the trace walks twice.
        area = polygon + len(c) / 2.0 + 1.0 if len(c) > 1 else 1.0
        if not (min_area <= area <= max_area):
            continue
        perimeter = cv2.arcLength(c, True)
        circularity = 4.0 * math.pi * polygon / (perimeter * perimeter) if perimeter > 0 else 0.0
        if circularity < min_circularity:
            continue
        m = cv2.moments(c)
        if m["m00"] > 0:
            centre = (m["m10"] / m["m00"], m["m01"] / m["m00"])
        else:  # a line or a single pixel: the polygon has no area
            mean = c.reshape(-1, 2).mean(axis=0)
            centre = (float(mean[0]), float(mean[1]))
        _, enclosing = cv2.minEnclosingCircle(c)
        blobs.append(
            Blob(
                centre=(float(centre[0]), float(centre[1])),
                radius=math.sqrt(area / math.pi),
                enclosing_radius=float(enclosing),
                area=float(area),
                bbox=tuple(int(v) for v in cv2.boundingRect(c)),
                circularity=float(circularity),
                perimeter=float(perimeter),
            )
        )
    blobs.sort(key=lambda b: b.area, reverse=True)
    return blobs


def color_blobs(
    bgr,
    lower,
    upper,
    min_radius: float = 0.0,
    max_radius: float = math.inf,
    *,
    roi=None,
    **kw,
) -> list[Blob]:
    """Blobs of one colour: :func:`hsv_mask` then :func:`find_blobs`.

    Parameters
    ----------
    bgr : (H, W, 3) uint8 ndarray
    lower, upper : sequence of 3 numbers
        HSV bounds as for :func:`hsv_mask` (hue wraps when ``lower[0] > upper[0]``).
    min_radius, max_radius : float
        Keep blobs whose equivalent-area radius is in this range (pixels).
    roi : (x, y, w, h), optional
        Search only this window (clipped to the image), e.g. around a tracker's
        prediction; returned coordinates are still full-image pixels.
    **kw
        `min_area`, `max_area`, `min_circularity` for :func:`find_blobs`.

    Returns
    -------
    blobs : list of Blob
        Largest first.
    """
    bgr = check_image(bgr, "bgr", ndim=3, channels=(3,), dtype=np.uint8)
    x0 = y0 = 0
    if roi is not None:
        x0, y0, x1, y1 = _clip_roi(roi, bgr.shape)
        bgr = bgr[y0:y1, x0:x1]
        if bgr.size == 0:
            return []
    blobs = [
        b for b in find_blobs(hsv_mask(bgr, lower, upper), **kw) if min_radius <= b.radius <= max_radius
    ]
    if x0 or y0:
        blobs = [_shifted(b, x0, y0) for b in blobs]
    return blobs


def _clip_roi(roi, shape):
    try:
        x, y, w, h = (int(round(float(v))) for v in roi)
    except (TypeError, ValueError):
        raise ValueError(f"roi must be (x, y, w, h), got {roi!r}") from None
    if w < 0 or h < 0:
        raise ValueError(f"roi width and height must be non-negative, got {roi!r}")
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, shape[1]), min(y + h, shape[0])
    return x0, y0, max(x0, x1), max(y0, y1)


def _shifted(b: Blob, dx: int, dy: int) -> Blob:
    x, y, w, h = b.bbox
    return Blob(
        centre=(b.centre[0] + dx, b.centre[1] + dy), radius=b.radius, enclosing_radius=b.enclosing_radius,
        area=b.area, bbox=(x + dx, y + dy, w, h), circularity=b.circularity, perimeter=b.perimeter,
    )

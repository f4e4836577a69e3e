"""The four corners of a quadrilateral target (a tile) in an image, to sub-pixel accuracy.

The quadrilateral is found coarsely from an Otsu threshold and its outer contour, then
each side is refined from the gray levels: along profiles across the side, the edge is
located to sub-pixel precision from the area under the normalised profile, a line is
fitted to these edge points by total least squares, and the corners are the intersections
of adjacent lines. On rendered tiles (``render_plane`` with ``supersample=2``) the corners
are within 0.06 px of the exact projection (tests/vision/test_corners.py).
"""

from __future__ import annotations

import cv2
import numpy as np

POLARITIES = ("auto", "bright", "dark")

# Half-length of the intensity profile across an edge (pixels) and its sampling step.
_PROFILE_HALF = 3.0
_PROFILE_STEP = 0.25


def _gray(image) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise TypeError(f"image must be uint8, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 2:
        return image
    raise ValueError(f"image must be (H, W) gray or (H, W, 3) BGR, got shape {image.shape}")


def order_corners(corners) -> np.ndarray:
    """Order 4 points top-left, top-right, bottom-right, bottom-left.

    Points are sorted clockwise on screen (image y points down) around their centroid,
    starting from the one with the smallest ``u + v``.
    """
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    d = c - c.mean(axis=0)
    c = c[np.argsort(np.arctan2(d[:, 1], d[:, 0]))]
    start = int(np.argmin(c.sum(axis=1)))
    return np.roll(c, -start, axis=0)


def find_quads(image, polarity: str = "auto", min_area: float = 100.0, border: float = 2.0) -> list[np.ndarray]:
    """Coarse corners of every convex quadrilateral region, largest first.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8 ndarray
    polarity : {'auto', 'bright', 'dark'}
        Whether the target is brighter or darker than its surroundings; ``auto`` takes
        the opposite of the image border's majority.
    min_area : float
        Smallest region area in pixels.
    border : float
        Quads with a corner closer than this to the image edge are cut by the frame and
        dropped.

    Returns
    -------
    list of (4, 2) float arrays, pixel corners ordered TL, TR, BR, BL.
    """
    gray = _gray(image)
    if polarity not in POLARITIES:
        raise ValueError(f"polarity must be one of {POLARITIES}, got {polarity!r}")
    thr, binary = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if polarity == "auto":
        ring = np.concatenate([binary[0], binary[-1], binary[:, 0], binary[:, -1]])
        polarity = "dark" if np.count_nonzero(ring) > ring.size // 2 else "bright"
    if polarity == "dark":
        binary = cv2.bitwise_not(binary)
    contours, _ = cv2.findContours(binary, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    h, w = gray.shape
    quads = []
    for cnt in contours:
        area = cv2.contourArea(cnt)
        if area < min_area:
            continue
        poly = cv2.approxPolyDP(cnt, 0.02 * cv2.arcLength(cnt, True), True)
        if len(poly) != 4 or not cv2.isContourConvex(poly):
            continue
        p = poly.reshape(4, 2).astype(float)
        if (p[:, 0] < border).any() or (p[:, 1] < border).any() or (p[:, 0] > w - 1 - border).any() \
                or (p[:, 1] > h - 1 - border).any():
            continue
        quads.append((area, order_corners(p)))
    quads.sort(key=lambda a: -a[0])
    return [q for _, q in quads]


def refine_quad_corners(image, corners, iterations: int = 2) -> np.ndarray:
    """Sub-pixel corners from coarse ones, by fitting a line to each side's edge.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8 ndarray
    corners : (4, 2) array
        Coarse corners (within about 2 pixels), in order around the quad.
    iterations : int
        Refinement passes; each re-samples the sides between the previous corners.

    Returns
    -------
    (4, 2) float array, same order as ``corners``.
    """
    gray = _gray(image)
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    # Work on a float copy of the quad's bounding box only (a full-frame conversion
    # costs more than the whole refinement).
    pad = _PROFILE_HALF + 4.0
    x0 = int(max(0, np.floor(c[:, 0].min() - pad)))
    y0 = int(max(0, np.floor(c[:, 1].min() - pad)))
    x1 = int(min(gray.shape[1], np.ceil(c[:, 0].max() + pad) + 1))
    y1 = int(min(gray.shape[0], np.ceil(c[:, 1].max() + pad) + 1))
    roi = gray[y0:y1, x0:x1].astype(np.float32)
    origin = np.array([x0, y0], dtype=float)
    c = c - origin
    offs = np.arange(-_PROFILE_HALF, _PROFILE_HALF + 1e-9, _PROFILE_STEP)
    for _ in range(iterations):
        a, b = c, np.roll(c, -1, axis=0)
        length = np.hypot(*(b - a).T)
        if length.min() < 4 * _PROFILE_HALF:
            raise ValueError(f"a quad side is {length.min():.1f} px long, too short to refine")
        t = (b - a) / length[:, None]
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        m = int(np.clip(length.min() / 2, 8, 64))
        # Stay clear of the corners, where a profile would cross two edges.
        margin = np.minimum(0.45, (_PROFILE_HALF + 2.0) / length)
        frac = margin[:, None] + np.linspace(0.0, 1.0, m)[None, :] * (1 - 2 * margin[:, None])
        base = a[:, None, :] + frac[..., None] * (b - a)[:, None, :]          # (4, m, 2)
        pts = base[:, :, None, :] + offs[None, None, :, None] * n[:, None, None, :]  # (4, m, K, 2)
        pts = pts.reshape(4 * m, offs.size, 2).astype(np.float32)
        prof = cv2.remap(roi, pts[..., 0], pts[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        edge, ok = _edge_points(prof, base.reshape(-1, 2), np.repeat(n, m, axis=0), offs)
        lines = [_fit_line(edge[i * m:(i + 1) * m][ok[i * m:(i + 1) * m]]) for i in range(4)]
        c = np.array([_intersect(lines[i - 1], lines[i]) for i in range(4)])
    return c + origin


def _edge_points(prof, base, n, offs):
    """Edge position along each profile ``(P, K)``: points ``(P, 2)`` and a validity mask.

    The profile, normalised to 0 on the near side and 1 on the far side, integrates to
    the distance from the edge to the profile's end: for an area-sampled step edge (what
    a sensor pixel records) this is exact whatever the edge's phase against the pixel
    grid, where a mid-level crossing is biased by up to a quarter of a pixel.
    """
    lo = prof[:, :3].mean(axis=1)
    hi = prof[:, -3:].mean(axis=1)
    contrast = hi - lo
    ok = np.abs(contrast) > 10
    v = (prof - lo[:, None]) / np.where(ok, contrast, 1.0)[:, None]
    step = offs[1] - offs[0]
    area = step * (v.sum(axis=1) - 0.5 * (v[:, 0] + v[:, -1]))
    d = offs[-1] - area
    return base + d[:, None] * n, ok


def _fit_line(pts):
    """Total-least-squares line ``(centre, unit direction)`` through points ``(P, 2)``."""
    if len(pts) < 3:
        raise ValueError("too few edge points found along a quad side")
    centre = pts.mean(axis=0)
    d = pts - centre
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return centre, np.array([np.cos(ang), np.sin(ang)])


def _intersect(l1, l2) -> np.ndarray:
    (p, d), (q, e) = l1, l2
    A = np.column_stack([d, -e])
    s = np.linalg.solve(A, q - p)
    return p + s[0] * d


def detect_quad_corners(image, polarity: str = "auto", near=None, min_area: float = 100.0):
    """The 4 sub-pixel corners of a quadrilateral target, TL, TR, BR, BL, or ``None``.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8 ndarray
        Gray or BGR image with a target brighter (or darker) than its surroundings.
    polarity : {'auto', 'bright', 'dark'}
    near : (2,) array, optional
        Pick the quad whose centroid is nearest this pixel (tracking one tile among
        many); default: the largest quad.
    min_area : float
        Smallest target area in pixels.

    Returns
    -------
    corners : (4, 2) float ndarray or None
        Pixel coordinates (pixel centres at integers), None when no quad is found.
    """
    quads = find_quads(image, polarity=polarity, min_area=min_area)
    if not quads:
        return None
    if near is not None:
        near = np.asarray(near, dtype=float)
        quads.sort(key=lambda q: float(np.sum((q.mean(axis=0) - near) ** 2)))
    try:
        return refine_quad_corners(image, quads[0])
    except (ValueError, np.linalg.LinAlgError):
        return None

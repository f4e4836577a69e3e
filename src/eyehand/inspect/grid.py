"""The tile lattice of a photographed wall: grout lines to a wall-to-image homography.

Coarse: Canny edges and the standard Hough transform on a reduced image (run once per
dominant edge direction, over a window of angles around it) give candidate lines, clustered into two families by angle (doubled-angle k-means, so θ and θ + π agree).
In each family the two edges of a grout band merge into one line, and lines get integer
lattice indices by walking out from the image centre with a spacing that may change
smoothly (perspective). Intersections of the indexed lines give a first homography from
lattice coordinates ``(i, j)`` — column line i, row line j — to the image.

Fine: every grout line is re-measured at full resolution from intensity profiles across
it (centre and width at half contrast, sub-pixel), refitted, and the homography is
re-estimated from the intersections of the refined lines. Tile faces are the lattice
cells shrunk by half the measured grout width.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from eyehand.vision.edges import canny
from eyehand.vision.hough import hough_lines


class GridNotFound(ValueError):
    """No tile lattice could be fitted; the message says why."""


@dataclass(frozen=True)
class Cell:
    row: int
    col: int
    corners: np.ndarray  # (4, 2) face corners in image px: TL, TR, BR, BL
    partial: bool


@dataclass(frozen=True)
class Grid:
    """A fitted tile lattice.

    ``image_from_lattice`` maps lattice points ``(i, j, 1)`` to image pixels; grout line
    centres are at integer ``i`` (columns) and ``j`` (rows), within ``i_range`` and
    ``j_range`` (inclusive). ``grout_half`` is half the grout width in lattice units
    ``(across column lines, across row lines)``.
    """

    image_from_lattice: np.ndarray
    i_range: tuple[int, int]
    j_range: tuple[int, int]
    grout_half: tuple[float, float]
    light_grout: bool
    residual_px: float
    image_size: tuple[int, int]  # (width, height)
    line_evidence: tuple[float, ...] = ()  # per refined line: share of profiles crossing a band
    line_contrast: tuple[float, ...] = ()  # per refined line: band depth / face brightness
    line_scatter: tuple[float, ...] = ()  # per refined line: band-centre scatter / pitch
    line_axis: tuple[int, ...] = ()  # per refined line: 0 column line, 1 row line
    #: Running bond ``(head axis, s, direction, phase)``: the lines of ``head`` axis are head
    #: joints, and line k is one in course r when ``(k - direction · r) mod s == phase``; a
    #: tile spans s lattice units along the courses. None for stack bond.
    bond: tuple[int, int, int, int] | None = None

    def weakest_family_evidence(self) -> float:
        """The lower of the two families' median line evidence (0 when none was measured)."""
        ev, ax = np.asarray(self.line_evidence), np.asarray(self.line_axis)
        if len(ev) == 0 or len(ax) != len(ev):
            return 0.0
        return float(min(np.median(ev[ax == a]) if (ax == a).any() else 0.0 for a in (0, 1)))

    def pitch_px(self) -> float:
        """Median side in pixels of the cells between the outermost grout lines."""
        i0, i1 = self.i_range
        j0, j1 = self.j_range
        jj, ii = np.mgrid[j0:max(j1, j0 + 1), i0:max(i1, i0 + 1)]
        a = self.to_image(np.column_stack([ii.ravel(), jj.ravel()]))
        b = self.to_image(np.column_stack([ii.ravel() + 1, jj.ravel()]))
        c = self.to_image(np.column_stack([ii.ravel(), jj.ravel() + 1]))
        return float(np.median(np.minimum(np.linalg.norm(b - a, axis=1), np.linalg.norm(c - a, axis=1))))

    def to_image(self, lattice_pts) -> np.ndarray:
        p = np.column_stack([np.asarray(lattice_pts, float), np.ones(len(lattice_pts))])
        q = p @ self.image_from_lattice.T
        return q[:, :2] / q[:, 2:]

    def cells(self, min_visible_fraction: float = 0.05) -> list[Cell]:
        """Every tile face that shows in the image, rows top to bottom, cols left to right.

        Cells one step outside the outermost grout lines are included when enough of
        them is visible; a face with any corner outside the image is ``partial``.
        """
        W, H = self.image_size
        frame = np.float32([[0, 0], [W - 1, 0], [W - 1, H - 1], [0, H - 1]])
        hx, hy = self.grout_half
        out = []
        jj, ii, wi, wj = self._cell_origins()
        # Every candidate face at once: (cells, 4 corners, 2) image points.
        lat = np.stack([np.stack([ii + hx, jj + hy], -1), np.stack([ii + wi - hx, jj + hy], -1),
                        np.stack([ii + wi - hx, jj + wj - hy], -1), np.stack([ii + hx, jj + wj - hy], -1)], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            corners = self.to_image(lat.reshape(-1, 2)).reshape(-1, 4, 2)
        if self.bond is not None:  # tiles numbered along the courses, one per s lattice units
            head, s = self.bond[:2]
            ii, jj = (ii // s, jj) if head == 0 else (ii, jj // s)
        for j, i, c in zip(jj, ii, corners):
            if not np.isfinite(c).all():
                continue
            area = abs(cv2.contourArea(c.astype(np.float32)))
            if area < 1:
                continue
            inside = (c[:, 0] >= -0.5) & (c[:, 0] <= W - 0.5) & (c[:, 1] >= -0.5) & (c[:, 1] <= H - 0.5)
            if not inside.all():
                inter = cv2.intersectConvexConvex(c.astype(np.float32), frame)[0]
                if inter / area < min_visible_fraction:
                    continue
            out.append((int(j), int(i), c, not inside.all()))
        if not out:
            return []
        jmin = min(o[0] for o in out)
        imin = min(o[1] for o in out)
        return [Cell(j - jmin, i - imin, c, p) for j, i, c, p in out]


    def _cell_origins(self):
        """Lattice origins ``(j, i)`` of every candidate face and its size ``(wi, wj)``."""
        i0, i1 = self.i_range
        j0, j1 = self.j_range
        if self.bond is None:
            jj, ii = np.mgrid[j0 - 1 : j1 + 1, i0 - 1 : i1 + 1]
            return jj.ravel(), ii.ravel(), 1, 1
        head, s, direction, phase = self.bond
        jj, ii = np.mgrid[j0 - s : j1 + 1, i0 - s : i1 + 1]
        jj, ii = jj.ravel(), ii.ravel()
        # A face starts at a head joint of its course and spans s lattice units along it.
        k, course = (ii, jj) if head == 0 else (jj, ii)
        joint = (k - direction * course) % s == phase
        lo, hi = (j0 - 1, j1) if head == 0 else (i0 - 1, i1)
        keep = joint & (course >= lo) & (course <= hi)
        return jj[keep], ii[keep], (s if head == 0 else 1), (1 if head == 0 else s)


def _line_from_rho_theta(rho, theta) -> np.ndarray:
    return np.array([np.cos(theta), np.sin(theta), -rho])


def _families(lines: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Split (N, 2) [rho, theta] lines into the two directions of the lattice."""
    if len(lines) < 4:
        return None
    doubled = np.column_stack([np.cos(2 * lines[:, 1]), np.sin(2 * lines[:, 1])]).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    _, labels, centres = cv2.kmeans(doubled, 2, None, crit, 3, cv2.KMEANS_PP_CENTERS)
    labels = labels.ravel()
    a, b = lines[labels == 0], lines[labels == 1]
    # The two directions of a lattice are far apart (perpendicular on the wall).
    angle = np.degrees(np.arccos(np.clip(centres[0] @ centres[1] / (np.linalg.norm(centres[0]) * np.linalg.norm(centres[1]) + 1e-12), -1, 1))) / 2
    if len(a) < 2 or len(b) < 2 or angle < 25:
        return None
    return a, b


def _mean_normal(lines: np.ndarray) -> np.ndarray:
    """Mean unit normal of lines, from the doubled angle (sign-free)."""
    c, s = np.cos(2 * lines[:, 1]).mean(), np.sin(2 * lines[:, 1]).mean()
    t = 0.5 * np.arctan2(s, c)
    return np.array([np.cos(t), np.sin(t)])


def _index_family(lines: np.ndarray, normal: np.ndarray, centre: np.ndarray, extent: float):
    """Merge edge pairs into grout lines and give them integer lattice indices.

    Returns a dict {index: homogeneous line (3,)} in the reduced image's pixels.
    """
    hom = np.array([_line_from_rho_theta(r, t) for r, t in lines])
    hom[(hom[:, :2] @ normal) < 0] *= -1
    hom /= np.linalg.norm(hom[:, :2], axis=1, keepdims=True)
    pos = -(hom[:, :2] @ centre + hom[:, 2]) / (hom[:, :2] @ normal)
    order = np.argsort(pos)
    pos, hom = pos[order], hom[order]
    gaps = np.diff(pos)
    if len(gaps) == 0:
        return {}
    # Edges of one grout band (and Hough's near-duplicate peaks) sit much closer together
    # than neighbouring grout lines; the widest gap is at least one lattice pitch.
    merge_gap = max(2.0, 0.25 * gaps.max())
    groups = [[0]]
    for k, g in enumerate(gaps, start=1):
        if g < merge_gap:
            groups[-1].append(k)
        else:
            groups.append([k])
    cand_pos = np.array([pos[g].mean() for g in groups])
    cand_line = np.array([hom[g].mean(axis=0) for g in groups])
    if len(cand_pos) < 2:
        return {}
    big = np.diff(cand_pos)
    spacing = np.median(big[big > 0.5 * np.median(big)]) if len(big) else 0
    if spacing <= 2:
        return {}
    start = int(np.argmin(np.abs(cand_pos)))
    found = {0: start}
    for direction in (1, -1):
        last_pos = cand_pos[start]
        step = spacing
        prev_step = None
        idx = 0
        misses = 0
        while abs(last_pos) < extent + step and misses < 3:
            idx += direction
            pred = last_pos + direction * step
            k = int(np.argmin(np.abs(cand_pos - pred)))
            if abs(cand_pos[k] - pred) < 0.22 * step and k not in found.values():
                new_step = abs(cand_pos[k] - last_pos)
                found[idx] = k
                # Let the spacing drift (perspective) by at most ~18 % per line.
                if prev_step is not None or misses == 0:
                    step *= np.clip(new_step / step, 0.85, 1.18)
                prev_step = new_step
                last_pos = cand_pos[k]
                misses = 0
            else:
                last_pos = pred
                misses += 1
    return {i: cand_line[k] for i, k in found.items()}


def _intersections(i_lines: dict, j_lines: dict):
    """Every crossing of a column line with a row line: lattice (i, j) and image points."""
    if not i_lines or not j_lines:
        return np.zeros((0, 2)), np.zeros((0, 2))
    ii, li = np.array(list(i_lines)), np.array(list(i_lines.values()))
    jj, lj = np.array(list(j_lines)), np.array(list(j_lines.values()))
    p = np.cross(li[:, None, :], lj[None, :, :]).reshape(-1, 3)
    lat = np.stack(np.meshgrid(ii, jj, indexing="ij"), axis=-1).reshape(-1, 2).astype(float)
    ok = np.abs(p[:, 2]) > 1e-12
    return lat[ok], p[ok, :2] / p[ok, 2:]


def _edge_map(small: np.ndarray):
    """Canny edges of the reduced image, and the gradient (gx, gy) they were found on."""
    # Thresholds from the gradient distribution rather than the intensity median: thin
    # grout on a bright wall has gradients far below the median intensity.
    small = cv2.GaussianBlur(small, (0, 0), 1.0)
    gx = cv2.Sobel(small, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(small, cv2.CV_32F, 0, 1)
    high = float(max(40.0, np.percentile(cv2.magnitude(gx, gy)[::2, ::2], 93)))
    return canny(small, low=0.4 * high, high=high), gx, gy


HOUGH_THETA = np.pi / 360
FAMILY_WINDOW = np.radians(30)  # line-normal spread within one family (perspective, noise)


def _hough_by_orientation(edges, gx, gy, threshold):
    """Hough lines of the two dominant edge orientations, each searched only within
    ``FAMILY_WINDOW`` of its direction by the pixels whose gradient points that way.

    Each edge pixel votes over 60° of line angles instead of 180°: the same lines as one
    full transform at about a third of the cost. None when the edges do not show two
    dominant directions at least 25° apart (then the caller runs the full transform).
    """
    pts = cv2.findNonZero(edges)
    if pts is None:
        return None
    xs, ys = pts.reshape(-1, 2).T
    normal = np.arctan2(gy[ys, xs], gx[ys, xs]) % np.pi  # the gradient is normal to its line
    hist = np.bincount(np.minimum((normal * (180 / np.pi)).astype(int), 179), minlength=180).astype(float)
    hist = sum(np.roll(hist, k) for k in range(-2, 3))  # 5-degree circular smoothing
    peaks = [int(np.argmax(hist))]
    away = np.abs((np.arange(180) - peaks[0] + 90) % 180 - 90) > 25
    peaks.append(int(np.argmax(np.where(away, hist, 0))))
    if hist[peaks[1]] < 0.1 * hist[peaks[0]]:
        return None
    centres = np.radians(np.array(peaks) + 0.5)
    dist = np.abs((normal[:, None] - centres[None, :] + np.pi / 2) % np.pi - np.pi / 2)
    nearest = np.argmin(dist, axis=1)
    found = []
    for f, c in enumerate(centres):
        pick = (nearest == f) & (dist[:, f] < FAMILY_WINDOW)
        # A window across theta = 0 / pi is searched in the transposed image, where the
        # normal angle is pi/2 - theta: one window, away from the ends.
        flip = not FAMILY_WINDOW <= c <= np.pi - FAMILY_WINDOW
        sub = np.zeros(edges.shape[::-1] if flip else edges.shape, np.uint8)
        if flip:
            sub[xs[pick], ys[pick]] = 255
            c = np.pi / 2 - c if c < np.pi / 2 else 1.5 * np.pi - c
        else:
            sub[ys[pick], xs[pick]] = 255
        lo = np.floor((c - FAMILY_WINDOW) / HOUGH_THETA) * HOUGH_THETA  # on the full grid
        hi = np.ceil((c + FAMILY_WINDOW) / HOUGH_THETA) * HOUGH_THETA
        lines = hough_lines(sub, rho=1.0, theta=HOUGH_THETA, threshold=threshold, min_theta=lo, max_theta=hi, votes=True)
        if flip:
            theta = np.pi / 2 - lines[:, 1]
            lines[:, 0] = np.where(theta < 0, -lines[:, 0], lines[:, 0])
            lines[:, 1] = np.where(theta < 0, theta + np.pi, theta)
        found.append(lines)
    lines = np.concatenate(found)
    return lines[np.argsort(-lines[:, 2], kind="stable"), :2]


def _ridge_map(small: np.ndarray) -> np.ndarray:
    # Thin grout (1-3 px) is seen better as a ridge (top-hat) than as two edges.
    se = cv2.getStructuringElement(cv2.MORPH_RECT, (7, 7))
    ridge = np.maximum(cv2.morphologyEx(small, cv2.MORPH_TOPHAT, se), cv2.morphologyEx(small, cv2.MORPH_BLACKHAT, se))
    return (ridge > max(15.0, float(np.percentile(ridge, 93)))).astype(np.uint8) * 255


def _coarse(gray: np.ndarray, max_side: int, ridges: bool = False):
    """First lattice from a reduced image's edges, or its ridges (thin grout)."""
    H, W = gray.shape
    f = min(1.0, max_side / max(H, W))
    k = int(np.ceil(1 / f))
    if f < 1 and max(H, W) // k >= 0.75 * max_side:
        # An integer shrink (a few pixels cropped off the right and bottom to make it
        # exact) takes OpenCV's fast pixel-area path, several times faster than a
        # fractional one.
        f = 1.0 / k
        small = cv2.resize(gray[: H - H % k, : W - W % k], (W // k, H // k), interpolation=cv2.INTER_AREA)
    elif f < 1:
        small = cv2.resize(gray, (int(round(W * f)), int(round(H * f))), interpolation=cv2.INTER_AREA)
    else:
        small = gray
    h, w = small.shape
    threshold = int(0.22 * min(h, w))
    lines = None
    if ridges:
        edges = _ridge_map(small)
    else:
        edges, gx, gy = _edge_map(small)
        lines = _hough_by_orientation(edges, gx, gy, threshold)
    if lines is None:  # ridges, or edges without two dominant directions: every angle
        lines = hough_lines(edges, rho=1.0, theta=HOUGH_THETA, threshold=threshold)
    if len(lines) > 400:
        lines = lines[:400]
    fam = _families(lines)
    if fam is None:
        raise GridNotFound("no two families of straight grout lines found")
    centre = np.array([(w - 1) / 2, (h - 1) / 2])
    extent = 0.5 * np.hypot(w, h)
    a, b = fam
    na, nb = _mean_normal(a), _mean_normal(b)
    # Column lines are the more vertical family: their normal points along image x.
    if abs(na[0]) < abs(nb[0]):
        a, b, na, nb = b, a, nb, na
    if na[0] < 0:
        na = -na
    if nb[1] < 0:
        nb = -nb
    i_lines = _index_family(a, na, centre, extent)
    j_lines = _index_family(b, nb, centre, extent)
    if len(i_lines) < 2 or len(j_lines) < 2:
        raise GridNotFound("fewer than two grout lines in one direction")
    lat, img = _intersections(i_lines, j_lines)
    if len(lat) < 4:
        raise GridNotFound("too few grout-line crossings")
    Hs, inl = cv2.findHomography(lat, img, cv2.RANSAC if len(lat) > 4 else 0, 3.0)
    if Hs is None:
        raise GridNotFound("grout lines do not form a lattice")
    S = np.diag([1 / f, 1 / f, 1.0])
    # Pixel centres: full = (small + 0.5) / f - 0.5.
    S[:2, 2] = 0.5 / f - 0.5
    return S @ Hs, sorted(i_lines), sorted(j_lines)


def _profiles(gray_f32, H, fixed_axis, k, span, step_px, half_len, per_cell=5):
    """Sample intensity profiles across lattice line ``fixed_axis = k``.

    Returns sample points (N, 2), unit normals (N, 2), profiles (N, S), offsets (S,).
    """
    lat, d_lat = _line_samples(fixed_axis, k, span, per_cell)
    p = _apply(H, lat)
    q = _apply(H, lat + 1e-3 * d_lat)
    n = q - p
    with np.errstate(invalid="ignore", divide="ignore"):  # beyond the horizon: NaN, dropped later
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    offs = np.arange(-half_len, half_len + 1e-9, step_px)
    # x and y apart: an (N, S, 2) broadcast with a length-2 inner axis is several times slower.
    mx = (p[:, 0:1] + offs[None, :] * n[:, 0:1]).astype(np.float32)
    my = (p[:, 1:2] + offs[None, :] * n[:, 1:2]).astype(np.float32)
    # cv2.remap's maps are images, at most SHRT_MAX (32767) a side: long lines go in chunks.
    prof = np.concatenate([
        cv2.remap(gray_f32, mx[a : a + MAX_REMAP], my[a : a + MAX_REMAP], cv2.INTER_LINEAR,
                  borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
        for a in range(0, len(mx), MAX_REMAP)]) if len(mx) else np.zeros((0, len(offs)), np.float32)
    return p, n, prof, offs


MAX_REMAP = 30000


def _line_samples(fixed_axis, k, span, per_cell):
    """Lattice points along line ``fixed_axis = k``, ``per_cell`` per cell of ``span``,
    and the lattice direction across the line."""
    a, b = span
    ts = (np.arange(a, b, 1.0)[:, None] + np.linspace(0.2, 0.8, per_cell)[None, :]).ravel()
    if fixed_axis == 0:
        return np.column_stack([np.full_like(ts, k), ts]), np.array([1.0, 0.0])
    return np.column_stack([ts, np.full_like(ts, k)]), np.array([0.0, 1.0])


def _apply(H, pts):
    q = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    return q[:, :2] / q[:, 2:]


def _band_edges(prof: np.ndarray, offs: np.ndarray, sign: float):
    """Left/right half-contrast crossings of the grout band in each profile (sub-pixel)."""
    Q = sign * prof
    S = Q.shape[1]
    ends = np.concatenate([Q[:, : S // 6], Q[:, S - S // 6 :]], axis=1)
    # Profiles that run off the image (NaN there): the median of the rest.
    tile_level = _nanmedian_rows(ends)
    c0, c1 = S // 3, S - S // 3
    core = Q[:, c0:c1]
    kpk = np.argmax(np.where(np.isnan(core), -np.inf, core), axis=1) + c0
    peak = Q[np.arange(len(Q)), kpk]
    half = 0.5 * (tile_level + peak)
    idx = np.arange(S)[None, :]
    below = Q < half[:, None]
    left = np.where(below & (idx < kpk[:, None]), idx, -1).max(axis=1)
    right = np.where(below & (idx > kpk[:, None]), idx, S).min(axis=1)
    ok = (left >= 0) & (right < S) & ((peak - tile_level) > 10) & np.isfinite(tile_level)
    r = np.arange(len(Q))
    li = np.clip(left, 0, S - 2)
    ri = np.clip(right, 1, S - 1)
    step = offs[1] - offs[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        fl = (half - Q[r, li]) / (Q[r, li + 1] - Q[r, li])
        fr = (Q[r, ri - 1] - half) / (Q[r, ri - 1] - Q[r, ri])
    sl = offs[li] + np.clip(fl, 0, 1) * step
    sr = offs[ri - 1] + np.clip(fr, 0, 1) * step
    ok &= np.isfinite(sl) & np.isfinite(sr)
    # Band depth relative to the faces' brightness: the same grout reads the same in shade.
    with np.errstate(invalid="ignore", divide="ignore"):
        contrast = (peak - tile_level) / np.maximum(np.abs(tile_level), 16.0)
    return sl, sr, ok, contrast


def _nanmedian_rows(a: np.ndarray) -> np.ndarray:
    """``np.nanmedian(a, axis=1)`` (NaN for an all-NaN row) by one sort: NaNs sort last."""
    if a.shape[1] == 0:
        return np.full(len(a), np.nan)
    a = np.sort(a, axis=1)
    n = (~np.isnan(a)).sum(axis=1)
    r = np.arange(len(a))
    lo = a[r, np.maximum(n - 1, 0) // 2]
    hi = a[r, n // 2 - (n == 0)]
    return np.where(n > 0, 0.5 * (lo + hi), np.nan)


def _fit_line(points: np.ndarray) -> np.ndarray | None:
    """Robust total-least-squares line through points, as homogeneous (a, b, c)."""
    if len(points) < 3:
        return None
    keep = np.ones(len(points), bool)
    for _ in range(3):
        vx, vy, x0, y0 = cv2.fitLine(points[keep].astype(np.float32), cv2.DIST_L2, 0, 1e-3, 1e-3).ravel()
        line = np.array([vy, -vx, vx * y0 - vy * x0], float)
        d = np.abs(points @ line[:2] + line[2])
        thr = max(0.75, 3.0 * 1.4826 * np.median(d))
        new_keep = d < thr
        if new_keep.sum() < 3 or (new_keep == keep).all():
            break
        keep = new_keep
    return line


def find_grid(gray: np.ndarray, *, max_side: int = 1024) -> Grid:
    """Fit the tile lattice of a wall photo.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    max_side : int
        Size of the reduced image used for the coarse search.

    Returns
    -------
    Grid

    Raises
    ------
    GridNotFound
        With the reason, when no lattice of grout lines is found.
    """
    try:
        return _find_whole(gray, max_side)
    except GridNotFound as first:
        found = []
        for x0, y0, x1, y1 in _windows(*gray.shape):
            try:
                found.append(_shifted(_find_whole(gray[y0:y1, x0:x1], max_side), x0, y0, gray.shape))
            except GridNotFound:
                continue
        if not found:
            raise first from None
        # The window whose lattice holds the most measured grout lines, then the straightest.
        return max(found, key=lambda g: (len(g.line_evidence), -float(np.median(g.line_scatter))))


#: Sub-windows (fractions of the width and height: x0, y0, x1, y1) searched when the whole
#: photo shows no plausible lattice: a tiled region inside a cluttered photo (a floor below a
#: room, a wall beside a window) is the strongest line structure of some window of it.
WINDOWS = ((0.0, 0.4, 1.0, 1.0), (0.0, 0.0, 1.0, 0.6), (0.0, 0.0, 0.6, 1.0), (0.4, 0.0, 1.0, 1.0),
           (0.2, 0.2, 0.8, 0.8), (0.0, 0.5, 0.6, 1.0), (0.4, 0.5, 1.0, 1.0))


def _windows(H: int, W: int):
    for fx0, fy0, fx1, fy1 in WINDOWS:
        x0, y0, x1, y1 = int(fx0 * W), int(fy0 * H), int(fx1 * W), int(fy1 * H)
        if min(x1 - x0, y1 - y0) >= 32:
            yield x0, y0, x1, y1


def _shifted(grid: Grid, x0: int, y0: int, shape) -> Grid:
    """A lattice found in a window, in the whole photo's pixels."""
    T = np.array([[1.0, 0, x0], [0, 1, y0], [0, 0, 1]])
    return replace(grid, image_from_lattice=T @ grid.image_from_lattice, image_size=(shape[1], shape[0]))


def _find_whole(gray: np.ndarray, max_side: int) -> Grid:
    Himg, Wimg = gray.shape
    try:
        return _attempt(gray, max_side, False, Wimg, Himg)
    except GridNotFound as first:
        try:
            return _attempt(gray, max_side, True, Wimg, Himg)
        except GridNotFound:
            raise first from None


def _attempt(gray, max_side, ridges, Wimg, Himg) -> Grid:
    try:
        return _plausible(_fit(gray, _coarse(gray, max_side, ridges=ridges), Wimg, Himg))
    except (np.linalg.LinAlgError, cv2.error) as exc:
        # A degenerate lattice hypothesis (lines through one point, a singular homography).
        raise GridNotFound(f"grout lines do not form a lattice ({type(exc).__name__})") from None


#: Plausibility limits of a fitted lattice. Measured on generated walls and real tile photos
#: (accepted) against road asphalt and fabric-like textures (false lattices): grout bands
#: are found along ≥ 90 % of a real line and their centres scatter ≤ 0.5 % of the pitch
#: about the fit; a texture's "lines" show bands along 55–80 % and scatter 2–6 %.
MIN_MEDIAN_EVIDENCE = 0.85
MAX_MEDIAN_SCATTER = 0.01
MAX_RESIDUAL_PITCH = 0.05
#: Share of the lattice lines between the outermost two that must be measured as grout: on
#: real photos every correct lattice had all of them, each lattice with one missing had
#: taken a crack or a vein for a joint.
MIN_LINE_FILL = 0.85


def _plausible(grid: Grid) -> Grid:
    """``grid`` when it looks like grout, else :class:`GridNotFound` saying what failed."""
    ev = grid.weakest_family_evidence()
    sc = float(np.median(grid.line_scatter)) if grid.line_scatter else np.inf
    pitch = grid.pitch_px()
    if ev < MIN_MEDIAN_EVIDENCE:
        raise GridNotFound(f"implausible lattice: grout bands found along only {100 * ev:.0f} % of its lines")
    if sc > MAX_MEDIAN_SCATTER:
        raise GridNotFound(f"implausible lattice: its lines are not straight bands (scatter {100 * sc:.1f} % of the pitch)")
    ax = np.asarray(grid.line_axis)
    for a, (k0, k1) in ((0, grid.i_range), (1, grid.j_range)):
        if len(ax) == len(grid.line_evidence) and (ax == a).sum() < MIN_LINE_FILL * (k1 - k0 + 1):
            # Grout lines between the outermost ones missing: the pitch is a crack's or a
            # vein's (a lattice at half the tiles' pitch), not the joints'.
            raise GridNotFound(f"implausible lattice: {k1 - k0 + 1 - (ax == a).sum()} of its inner grout lines "
                               "show no band")
    if grid.residual_px > MAX_RESIDUAL_PITCH * pitch:
        raise GridNotFound(f"implausible lattice: line crossings {grid.residual_px:.1f} px off one lattice")
    return grid


def _measure_lines(g32, H, i_range, j_range, sign, per_cell, keep=(0.5, 0.5)):
    """Re-measure every grout line of lattice ``H`` from profiles across it.

    A line is refitted when bands are found along at least ``keep[axis]`` of its in-image
    profiles. Returns ``refined`` {axis: {k: line}}, the grout half-widths in lattice units
    per axis, per measured line its *evidence* (the share of its in-image profiles that
    cross a grout band of polarity ``sign``, the band's contrast relative to the faces'
    brightness, and for refitted lines the band centres' scatter over the pitch), and its
    *support* ``(first cell, shares per cell)``: the same share in each cell it runs along
    (NaN where most of the cell is outside the image).
    """
    Himg, Wimg = g32.shape
    refined = {0: {}, 1: {}}
    halfw = {0: [], 1: []}
    evidence = {0: {}, 1: {}}
    support = {0: {}, 1: {}}
    lattice_from_image = np.linalg.inv(H)
    for axis, rng_fixed, rng_span in ((0, i_range, j_range), (1, j_range, i_range)):
        # One line beyond each end too: Hough may have missed a short outer line.
        for k in range(rng_fixed[0] - 1, rng_fixed[1] + 2):
            span = (rng_span[0] - 1, rng_span[1] + 1)
            lat, d_lat = _line_samples(axis, k, span, 1)
            if len(lat) == 0:
                continue
            # The pitch in px along the normal, per sample: profiles reach 35 % of it.
            pitch = np.linalg.norm(_apply(H, lat + d_lat) - _apply(H, lat), axis=1)
            half_len = float(np.clip(np.median(pitch) * 0.35, 3, max(0.04 * max(Wimg, Himg), 0.15 * np.median(pitch))))
            half_len = min(half_len, 0.25 * max(Wimg, Himg))
            # At least ~40 profiles per line, however few (large) tiles are in view.
            n_per = max(per_cell, int(np.ceil(40 / (span[1] - span[0]))))
            p, n, prof, offs = _profiles(g32, H, axis, k, span, 0.5, half_len, n_per)
            inside = (p[:, 0] > 2) & (p[:, 0] < Wimg - 3) & (p[:, 1] > 2) & (p[:, 1] < Himg - 3)
            sl, sr, ok, contrast = _band_edges(prof, offs, sign)
            ok &= inside
            if inside.sum() >= 4:
                evidence[axis][k] = (float(ok.sum() / inside.sum()), float(np.median(contrast[ok])) if ok.any() else 0.0)
            support[axis][k] = (span[0], inside.reshape(-1, n_per), np.where(ok, contrast, np.nan).reshape(-1, n_per))
            if ok.sum() < 4 or ok.sum() < keep[axis] * inside.sum():
                continue
            centres = p[ok] + (0.5 * (sl[ok] + sr[ok]))[:, None] * n[ok]
            line = _fit_line(centres)
            if line is None:
                continue
            refined[axis][k] = line
            # How straight the band is: a grout line's centres scatter a pixel or less
            # about their fit, the "bands" found in a random texture by the pitch or more.
            scatter = float(np.median(np.abs(centres @ line[:2] + line[2])))
            evidence[axis][k] = (*evidence[axis][k], scatter / float(np.median(pitch)))
            # Grout width in lattice units, from the two edge points of each profile.
            e_l = _apply(lattice_from_image, p[ok] + sl[ok, None] * n[ok])
            e_r = _apply(lattice_from_image, p[ok] + sr[ok, None] * n[ok])
            halfw[axis].extend(0.5 * np.abs(e_r[:, axis] - e_l[:, axis]))
    return refined, halfw, evidence, {ax: _cell_support(support[ax]) for ax in (0, 1)}


def _cell_support(lines: dict) -> dict:
    """Per line, ``(first cell, share per cell)`` of profiles crossing a band at least 40 %
    as deep as the family's median band (NaN where most of the cell is outside the image).

    The depth gate matters on rough faces (brick, stone), where a shallow dip shows in
    almost any profile and only the joints are deep.
    """
    all_c = np.concatenate([c.ravel() for _, _, c in lines.values()]) if lines else np.zeros(0)
    ref = float(np.nanmedian(all_c)) if np.isfinite(all_c).any() else np.inf
    out = {}
    for k, (t0, inside, c) in lines.items():
        ins = inside.sum(axis=1)
        deep = (np.nan_to_num(c, nan=-np.inf) >= 0.4 * ref).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k] = (t0, np.where(ins >= 0.5 * inside.shape[1], deep / ins, np.nan))
    return out


def _support(refined) -> int:
    return min(len(refined[0]), len(refined[1]))


def _refine(g32, H, i_range, j_range, sign, keep):
    """Two measuring passes (2 then 5 profiles per cell): refined lines, the homography
    through their crossings, the index ranges, and the last pass's measurements."""
    # A quick pass to settle H, then the measuring pass; a false lattice in a textured
    # close-up rarely survives being measured twice.
    for per_cell in (2, 5):
        refined, halfw, evidence, support = _measure_lines(g32, H, i_range, j_range, sign, per_cell, keep)
        if len(refined[0]) < 2 or len(refined[1]) < 2:
            raise GridNotFound("grout lines could not be measured along their length")
        lat, img = _intersections(refined[0], refined[1])
        Hn, _ = cv2.findHomography(lat, img, 0)
        if Hn is None:
            raise GridNotFound("refined grout lines do not form a lattice")
        H = Hn
        i_range = (min(refined[0]), max(refined[0]))
        j_range = (min(refined[1]), max(refined[1]))
    resid = float(np.sqrt(np.mean(np.sum((_apply(H, lat) - img) ** 2, axis=1))))
    return H, i_range, j_range, refined, halfw, evidence, support, resid


def _fit(gray, coarse, Wimg, Himg) -> Grid:
    H0, i_idx, j_idx = coarse
    i_range = (i_idx[0], i_idx[-1])
    j_range = (j_idx[0], j_idx[-1])
    g32 = gray.astype(np.float32)

    # Polarity: grout brighter or darker than the faces next to it; the one whose bands
    # are found along more of the lines (a face-centre vs line-sample comparison is fooled
    # by a crack or a pattern on one of a few visible tiles).
    trials = {}
    for sign in (1.0, -1.0):
        refined, _, evidence, _ = _measure_lines(g32, H0, i_range, j_range, sign, 2)
        score = sum(e[0] for ax in evidence.values() for e in ax.values())
        trials[sign] = (_support(refined), score)
    sign = max(trials, key=lambda s: trials[s])

    try:
        fit = _refine(g32, H0, i_range, j_range, sign, (0.5, 0.5))
        stack = _grid(fit, sign, Wimg, Himg)
        # On a rough face (brick) shallow dips make every head-joint line look continuous;
        # its deep bands still tell a running bond.
        bonded = [b for head in (0, 1) if (b := _detect_bond(fit[6], fit[3], head)) is not None]
        if bonded:
            return _grid(fit, sign, Wimg, Himg, bonded[0])
        if stack.weakest_family_evidence() >= MIN_MEDIAN_EVIDENCE:
            return stack
    except GridNotFound as exc:
        stack, why = None, exc
    # Running bond: the head joints of one family show in every s-th course only.
    for head in (0, 1):
        keep = (0.15, 0.5) if head == 0 else (0.5, 0.15)
        try:
            fit = _refine(g32, H0, i_range, j_range, sign, keep)
        except GridNotFound:
            continue
        bond = _detect_bond(fit[6], fit[3], head)
        if bond is not None:
            return _grid(fit, sign, Wimg, Himg, bond)
    if stack is None:
        raise why
    return stack


#: A running bond is accepted when deep head-joint bands show in the courses its pattern
#: puts them (median share of profiles ≥ 0.6) and at least 0.4 less in the others (rough
#: brick shows deep dips along ~40 % of a face; smooth tiles along none).
BOND_ON, BOND_GAP = 0.6, 0.4


def _detect_bond(support, refined, head: int):
    """``(head axis, s, direction, phase)`` of the running bond the head joints follow, or None.

    Head-joint line ``k`` is a joint in course ``r`` when ``(k - direction · r) mod s ==
    phase``: half bond s = 2, third bond s = 3 (the lattice pitch along the courses is then
    a tile width over s).
    """
    rows = []  # (k, course, share)
    for k in refined[head]:
        t0, shares = support[head][k]
        rows.extend((k, t0 + t, v) for t, v in enumerate(shares) if np.isfinite(v))
    if len(rows) < 6:
        return None
    k, r, v = (np.array(x) for x in zip(*rows))
    best = None
    for s in (2, 3):
        for direction in ((1,) if s == 2 else (1, -1)):
            for phase in range(s):
                on = (k - direction * r) % s == phase
                if on.sum() < 3 or (~on).sum() < 3:
                    continue
                m_on, m_off = float(np.median(v[on])), float(np.median(v[~on]))
                if m_on >= BOND_ON and m_on - m_off >= BOND_GAP and (best is None or m_on - m_off > best[0]):
                    best = (m_on - m_off, (head, s, direction, phase), m_on)
    return None if best is None else best[1]


def _grid(fit, sign, Wimg, Himg, bond=None) -> Grid:
    H, i_range, j_range, refined, halfw, evidence, support, resid = fit
    gh = (float(np.median(halfw[0])), float(np.median(halfw[1])))
    # Re-base indices so the first line found is 0 in each direction.
    T = np.array([[1, 0, i_range[0]], [0, 1, j_range[0]], [0, 0, 1.0]])
    kept = {ax: [evidence[ax][k] for k in refined[ax]] for ax in (0, 1)}
    if bond is not None:
        head, s, direction, phase = bond
        # A head-joint line's evidence is its share in the courses where it is a joint.
        on = []
        for k in refined[head]:
            t0, shares = support[head][k]
            mine = [v for t, v in enumerate(shares) if np.isfinite(v) and (k - direction * (t0 + t)) % s == phase]
            on.append(float(np.median(mine)) if mine else 0.0)
        kept[head] = [(e, *rest) for e, (_, *rest) in zip(on, kept[head])]
        # Phase relative to the re-based indices.
        base = (i_range[0], j_range[0])
        bond = (head, s, direction, (phase - base[head] + direction * base[1 - head]) % s)
    return Grid(
        image_from_lattice=H @ T,
        i_range=(0, i_range[1] - i_range[0]),
        j_range=(0, j_range[1] - j_range[0]),
        grout_half=gh,
        light_grout=bool(sign > 0),
        residual_px=resid,
        image_size=(Wimg, Himg),
        line_evidence=tuple(e[0] for ax in (0, 1) for e in kept[ax]),
        line_contrast=tuple(e[1] for ax in (0, 1) for e in kept[ax]),
        line_scatter=tuple(e[2] for ax in (0, 1) for e in kept[ax]),
        line_axis=tuple(ax for ax in (0, 1) for _ in kept[ax]),
        bond=bond,
    )


def straight_lines_through(gray: np.ndarray, *, min_length: float = 0.3, border: float = 0.08, max_side: int = 512) -> int:
    """How many distinct long straight lines run through the photo's interior.

    A close-up of one tile face shows at most one (a fairly straight crack, whose two edges
    are one line here; the face's own edges lie along the border). Two or more, parallel
    and apart or crossing, mean grout, a second tile, a frame or furniture: more than one
    face. Segments of at least ``min_length`` × the short image side (probabilistic Hough on
    the gradient-based Canny edges of a ``max_side`` reduction) whose midpoints lie more than
    ``border`` × the short side inside the frame count; segments within 6° and 4 % of the
    short side of each other are one line.
    """
    H, W = gray.shape
    f = min(1.0, max_side / max(H, W))
    small = cv2.resize(gray, (max(1, int(W * f)), max(1, int(H * f))), interpolation=cv2.INTER_AREA) if f < 1 else gray
    edges, _, _ = _edge_map(small)
    h, w = small.shape
    side = min(h, w)
    segs = cv2.HoughLinesP(edges, 1, np.pi / 360, threshold=int(0.2 * side), minLineLength=min_length * side,
                           maxLineGap=max(2, int(0.02 * side)))
    if segs is None:
        return 0
    x0, y0, x1, y1 = segs.reshape(-1, 4).astype(float).T
    mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    m = border * side
    inner = (mx > m) & (mx < w - 1 - m) & (my > m) & (my < h - 1 - m)
    lines = []  # (angle rad in [0, pi), signed distance of the line from the image centre)
    for a, b, c, d in zip(x0[inner], y0[inner], x1[inner], y1[inner]):
        t = np.arctan2(d - b, c - a) % np.pi
        n = np.array([-np.sin(t), np.cos(t)])
        lines.append((t, float(n @ (np.array([a, b]) - [w / 2, h / 2]))))
    distinct = []
    for t, r in lines:
        for t2, r2 in distinct:
            dt = abs((t - t2 + np.pi / 2) % np.pi - np.pi / 2)
            if dt < np.radians(6) and abs(r - r2 if abs(t - t2) < np.pi / 2 else r + r2) < 0.04 * side:
                break
        else:
            distinct.append((t, r))
    return len(distinct)

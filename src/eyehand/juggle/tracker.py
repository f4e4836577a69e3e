"""The ball detector on :mod:`eyehand.vision`: colour threshold, contours, a radius window,
a blur-robust radius with a calibrated threshold bias, and depth Z = f R / r.

Motion blur. During the exposure a ball of image radius r moving L pixels sweeps a capsule
(a rectangle 2r × L capped by two half discs). The report saw "several circles" in such a
blob and planned to average them; here the blob's filled area A and its minimum enclosing
circle R_e give r directly: A = π r² + 2 r L and R_e = r + L/2 eliminate L to
(4 − π) r² − 4 R_e r + A = 0, the smaller root of which is r (and L = 2 (R_e − r)). The
capsule's centroid is the ball's mid-exposure position. The HSV threshold cuts the
anti-aliased, blur-faded edge at some level, which biases r; :func:`calibrate_radius_bias`
fits that bias from frames of known balls and :class:`TrackerConfig` removes it.

Speed. A full-frame HSV conversion alone costs more than the 0.5 ms budget, so the whole
frame is searched at 1/``decimate`` resolution (nearest-neighbour subsampling) and each
candidate is then measured at full resolution inside a small window; a tracker that
already knows where to look passes windows (``rois``) and skips the coarse search.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import cv2
import numpy as np

from eyehand.vision.blobs import Blob, color_blobs, find_blobs, hsv_mask
from eyehand.vision.camera import PinholeCamera


@dataclass(frozen=True)
class TrackerConfig:
    """Detection parameters. HSV bounds in OpenCV units (hue 0–179)."""

    lower: tuple[int, int, int] = (4, 110, 80)
    upper: tuple[int, int, int] = (24, 255, 255)
    min_radius: float = 3.0
    max_radius: float = 60.0
    min_circularity: float = 0.6
    decimate: int = 4
    margin: int = 6
    ball_radius: float = 0.02
    bias_scale: float = 1.0
    bias_offset: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class BallDetection:
    """One ball in one frame.

    ``centre`` (u, v) px at mid-exposure; ``radius`` px (blur-robust, bias-corrected);
    ``raw_radius`` the equal-area radius of the thresholded blob; ``blur`` the streak length
    L px; ``depth`` Z = f R / r in m; ``c_P`` the camera-frame point (m).
    """

    centre: tuple[float, float]
    radius: float
    raw_radius: float
    blur: float
    depth: float
    c_P: tuple[float, float, float]
    circularity: float

    def to_dict(self) -> dict:
        return asdict(self)


def blur_robust_radius(area: float, enclosing_radius: float) -> tuple[float, float]:
    """Radius r and streak length L of a capsule with filled ``area`` and minimum enclosing
    circle radius ``enclosing_radius`` (pixels). A disc gives (sqrt(A/π), 0)."""
    Re = float(enclosing_radius)
    disc = 16.0 * Re * Re - 4.0 * (4.0 - math.pi) * area
    if disc < 0:  # fuller than a disc of radius Re can be (pixel effects): call it a disc
        return math.sqrt(area / math.pi), 0.0
    r = (4.0 * Re - math.sqrt(disc)) / (2.0 * (4.0 - math.pi))
    r = min(r, Re)
    return r, max(0.0, 2.0 * (Re - r))


def _measure(blob: Blob, cfg: TrackerConfig, camera: PinholeCamera | None) -> BallDetection | None:
    r_raw, L = blur_robust_radius(blob.area, blob.enclosing_radius)
    r = cfg.bias_scale * r_raw + cfg.bias_offset
    if not (cfg.min_radius <= r <= cfg.max_radius) or blob.circularity < cfg.min_circularity:
        return None
    # circularity of the capsule the blob should be, with slack for pixelisation; a blob far
    # less circular than its own capsule is a ball-coloured bar or crescent, not a ball
    cap = 4 * math.pi * (math.pi * r_raw**2 + 2 * r_raw * L) / (2 * math.pi * r_raw + 2 * L) ** 2
    if blob.circularity < 0.8 * cap:
        return None
    depth = math.nan
    c_P = (math.nan,) * 3
    if camera is not None:
        depth = camera.fx * cfg.ball_radius / r
        c_P = tuple(float(x) for x in camera.unproject([blob.centre], depth)[0])
    return BallDetection(blob.centre, r, blob.radius, L, depth, c_P, blob.circularity)


def detect_balls(bgr: np.ndarray, cfg: TrackerConfig | None = None, *, camera: PinholeCamera | None = None,
                 rois=None, max_balls: int = 4) -> list[BallDetection]:
    """Ball detections in one BGR frame, best (largest) first.

    Parameters
    ----------
    bgr : (H, W, 3) uint8 ndarray
    cfg : TrackerConfig
    camera : PinholeCamera, optional
        When given, each detection carries its depth and camera-frame point.
    rois : sequence of (x, y, w, h), optional
        Search only these windows (tracking mode); otherwise the decimated full frame.
    """
    cfg = cfg or TrackerConfig()
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8:
        raise ValueError(f"bgr must be an (H, W, 3) uint8 image, got {bgr.shape} {bgr.dtype}")
    H, W = bgr.shape[:2]
    m = cfg.margin
    if rois is None:
        d = max(1, int(cfg.decimate))
        small = cv2.resize(bgr, (W // d, H // d), interpolation=cv2.INTER_NEAREST) if d > 1 else bgr
        coarse = find_blobs(hsv_mask(small, cfg.lower, cfg.upper), min_area=2.0)
        rois = []
        for b in coarse:
            if b.radius * d > cfg.max_radius * 1.3 or (b.radius + 1.0) * d < cfg.min_radius:
                continue
            x, y, w, h = b.bbox
            if max(w, h) > 3 * min(w, h) + 2:
                continue  # a bar, not a ball (even a blurred one is at most ~2:1 here)
            rois.append((x * d - m - d, y * d - m - d, (w + 2) * d + 2 * m, (h + 2) * d + 2 * m))
    found: list[BallDetection] = []
    for roi in rois:
        blobs = color_blobs(bgr, cfg.lower, cfg.upper, roi=roi, min_area=4.0)
        for b in blobs[:1]:
            x, y, w, h = b.bbox
            rx, ry, rw, rh = roi
            if x <= max(rx, 0) or y <= max(ry, 0) or x + w >= min(rx + rw, W) or y + h >= min(ry + rh, H):
                # the blob touches the window edge: measure it again in a window around it
                b2 = color_blobs(bgr, cfg.lower, cfg.upper, roi=(x - 2 * m, y - 2 * m, w + 4 * m, h + 4 * m),
                                 min_area=4.0)
                b = b2[0] if b2 else b
            bx, by, bw, bh = b.bbox
            if bx <= 0 or by <= 0 or bx + bw >= W or by + bh >= H:
                continue  # cut by the image border: centroid and radius would be biased
            det = _measure(b, cfg, camera)
            if det is not None and all(math.dist(det.centre, f.centre) > 1.0 for f in found):
                found.append(det)
    found.sort(key=lambda d: d.radius, reverse=True)
    return found[:max_balls]


def associate(bgr: np.ndarray, tracks, cfg: TrackerConfig | None = None, *,
              camera: PinholeCamera | None = None, gate: float = 40.0) -> dict:
    """Give each tracked ball at most one detection in frame ``bgr``.

    ``tracks`` is a sequence of (key, predicted (u, v, r) px, gate_fn), gate_fn((u, v, r))
    the squared Mahalanobis distance of a detection from that track's prediction. Each
    track searches a window round its prediction; every (track, detection) pair inside
    ``gate`` competes and the closest pairs win, one detection per track and one track per
    detection, so two balls never share (or swap onto) one blob. Two balls whose predicted
    images overlap make one merged blob that fits neither: both get nothing that frame
    (they coast on their flight models) and re-acquire through the gate once apart.
    Returns {key: (u, v, r)}.
    """
    tracks = list(tracks)
    if not tracks:
        return {}
    rois = []
    for _, z, _ in tracks:
        half = int(2.5 * z[2] + 18)
        rois.append((int(z[0]) - half, int(z[1]) - half, 2 * half, 2 * half))
    dets = detect_balls(bgr, cfg, camera=camera, rois=rois)
    blocked = set()
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            zi, zj = tracks[i][1], tracks[j][1]
            if math.hypot(zi[0] - zj[0], zi[1] - zj[1]) < 1.2 * (zi[2] + zj[2]):
                blocked.update((i, j))
    pairs = []
    for k, d in enumerate(dets):
        zm = (d.centre[0], d.centre[1], d.radius)
        for i, (_, _, gate_fn) in enumerate(tracks):
            if i not in blocked:
                g = gate_fn(zm)
                if g < gate:
                    pairs.append((g, i, k, zm))
    out, used_t, used_d = {}, set(), set()
    for _, i, k, zm in sorted(pairs, key=lambda p: p[0]):
        if i not in used_t and k not in used_d:
            used_t.add(i)
            used_d.add(k)
            out[tracks[i][0]] = zm
    return out


def calibrate_radius_bias(frames, true_radii, cfg: TrackerConfig | None = None) -> TrackerConfig:
    """Fit the threshold bias r_true = s r + o from frames of single balls of known
    image radius (in the lab: a ball at known heights, the report's reference radius).

    Parameters
    ----------
    frames : sequence of (H, W, 3) uint8 ndarrays, one ball each
    true_radii : sequence of float, px
    """
    cfg = replace(cfg or TrackerConfig(), bias_scale=1.0, bias_offset=0.0, min_circularity=0.0)
    rows, target = [], []
    for img, r_true in zip(frames, true_radii):
        dets = detect_balls(img, cfg, max_balls=1)
        if dets:
            rows.append([dets[0].radius, 1.0])
            target.append(r_true)
    if len(rows) < 3:
        raise ValueError(f"need at least 3 frames with a detected ball to calibrate, got {len(rows)}")
    coef, *_ = np.linalg.lstsq(np.asarray(rows), np.asarray(target), rcond=None)
    return replace(cfg, bias_scale=float(coef[0]), bias_offset=float(coef[1]),
                   min_circularity=TrackerConfig().min_circularity)

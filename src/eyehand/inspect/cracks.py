"""Crack score maps and crack masks.

The classical detector looks for thin *dark* structures that are also *elongated*:

1. darkness ``D`` = morphological black-hat (closing minus image): how much darker a pixel
   is than its surroundings, in gray levels; it ignores slow lighting changes;
2. elongation ``e`` from the Hessian at the scale of strongest valley response
   (σ = 1, 2, 3 px): ``e = (λ1 − |λ2|) / λ1`` is 1 on a line and 0 on a round speckle;
3. score = logistic((D · e − contrast) / softness), in [0, 1].

A low-contrast vein fails step 3, a glaze speckle fails step 2, grout is outside the
rectified tile face. The mask keeps hysteresis-connected regions of the score that are long
enough, cut at half the local crack depth so its width is the crack's full width at half
maximum.

References
----------
Frangi et al., "Multiscale vessel enhancement filtering", MICCAI 1998,
doi:10.1007/BFb0056195 (the Hessian eigenvalue ratio used for elongation).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from eyehand.vision.color import to_gray

DETECTORS = ("classical", "learned")


@dataclass(frozen=True)
class CrackDetectorParams:
    """Parameters of the classical detector (pixels and gray levels)."""

    sigmas: tuple[float, ...] = (1.0, 2.0, 3.0)
    closing_radius: int = 6
    contrast: float = 22.0
    softness: float = 5.0
    high: float = 0.5
    low: float = 0.25
    min_length_px: float = 14.0
    border_px: int = 3


def _hessian_valley(gray: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Largest Hessian eigenvalue (σ²-normalised) and elongation at one scale."""
    g = cv2.GaussianBlur(gray, (0, 0), sigma)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3)
    half_trace = 0.5 * (dxx + dyy)
    root = np.sqrt((0.5 * (dxx - dyy)) ** 2 + dxy * dxy)
    l1 = half_trace + root  # > 0 across a dark valley
    l2 = half_trace - root
    with np.errstate(divide="ignore", invalid="ignore"):
        elong = np.where(l1 > 1e-6, (l1 - np.abs(l2)) / l1, 0.0)
    return (sigma * sigma) * l1, np.clip(elong, 0.0, 1.0).astype(np.float32)


def darkness(gray: np.ndarray, radius: int) -> np.ndarray:
    """Black-hat: how much darker than its neighbourhood each pixel is (float32)."""
    se = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, se).astype(np.float32)


def classical_score_map(image: np.ndarray, params: CrackDetectorParams = CrackDetectorParams()) -> np.ndarray:
    """Per-pixel crack score of the classical detector.

    Parameters
    ----------
    image : (H, W) uint8 gray or (H, W, 3) uint8 BGR ndarray

    Returns
    -------
    score : (H, W) float32 ndarray in [0, 1]
    """
    gray = to_gray(image).astype(np.float32)
    D = darkness(gray, params.closing_radius)
    best = None
    elong = None
    for s in params.sigmas:
        r, e = _hessian_valley(gray, s)
        if best is None:
            best, elong = r, e
        else:
            take = r > best
            best = np.where(take, r, best)
            elong = np.where(take, e, elong)
    z = (D * elong - params.contrast) / params.softness
    score = 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30)))
    b = params.border_px
    if b > 0:
        score[:b] = 0
        score[-b:] = 0
        score[:, :b] = 0
        score[:, -b:] = 0
    return score.astype(np.float32)


def crack_score_map(image: np.ndarray, *, detector: str = "classical", **options) -> np.ndarray:
    """Per-pixel crack score in [0, 1] with the chosen detector.

    Parameters
    ----------
    image : (H, W) uint8 gray or (H, W, 3) uint8 BGR ndarray
    detector : {"classical", "learned"}
    **options
        Fields of :class:`CrackDetectorParams` for the classical detector.
    """
    if detector == "classical":
        return classical_score_map(image, CrackDetectorParams(**options))
    if detector == "learned":
        from eyehand.inspect.learned import learned_score_map

        return learned_score_map(image)
    raise ValueError(f"detector must be one of {DETECTORS}, got {detector!r}")


def crack_mask(
    score: np.ndarray,
    image: np.ndarray | None = None,
    params: CrackDetectorParams = CrackDetectorParams(),
) -> np.ndarray:
    """Binary crack mask from a score map.

    Hysteresis (``params.high``/``params.low``), then components shorter than
    ``params.min_length_px`` (their skeleton's extent) are dropped. With the image given,
    each kept region is cut at half of the local crack depth, so the mask's width is the
    crack's full width at half maximum (what :func:`quantify` measures).

    Returns
    -------
    mask : (H, W) bool ndarray
    """
    low = score >= params.low
    n, labels = cv2.connectedComponents(low.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(score.shape, bool)
    peak = ndimage.maximum(score, labels, index=np.arange(1, n))
    keep = np.zeros(n, bool)
    keep[1:] = peak >= params.high
    mask = keep[labels]
    if image is not None and mask.any():
        gray = to_gray(image).astype(np.float32)
        D = darkness(gray, params.closing_radius)
        local_peak = cv2.dilate(D * mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9)))
        grown = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        mask = grown & (D >= 0.5 * local_peak) & (local_peak > 0)
    # Drop short pieces: the diagonal of a component's rotated bounding box bounds its length.
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    for k in range(1, n):
        if max(stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]) >= params.min_length_px:
            keep[k] = True
    return keep[labels]

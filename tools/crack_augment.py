"""Phone-photo augmentation and synthetic hard negatives for tools/train_crack_net.py.

Training-only (NumPy and OpenCV). Every function takes and returns a uint8 image (gray
or BGR) and, where the geometry changes, its float mask (1 = crack). Added structures
that are *not* cracks (grout lines, gloss highlights, speckle, shadows) leave the mask
as it is, so the net is taught that they score 0.
"""

from __future__ import annotations

import cv2
import numpy as np


def _as_float(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float32)


def _to_u8(x: np.ndarray) -> np.ndarray:
    return np.clip(x, 0, 255).astype(np.uint8)


def _broadcast(field: np.ndarray, image: np.ndarray) -> np.ndarray:
    return field[..., None] if image.ndim == 3 else field


def rescale(image: np.ndarray, mask: np.ndarray, factor: float):
    """Resize image and mask by ``factor`` (the mask re-thresholded at 0.5)."""
    h, w = mask.shape
    size = (max(16, round(w * factor)), max(16, round(h * factor)))
    image = cv2.resize(image, size, interpolation=cv2.INTER_AREA if factor < 1
                       else cv2.INTER_LINEAR)
    mask = cv2.resize(mask, size, interpolation=cv2.INTER_LINEAR)
    return image, (mask > 0.5).astype(np.float32)


def colour_cast(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """White-balance error: per-channel gains (colour) and a global gain and gamma."""
    x = _as_float(image)
    if image.ndim == 3:
        x = x * rng.uniform(0.75, 1.25, size=3)
    x = 255.0 * (np.clip(x * rng.uniform(0.7, 1.3), 0, 255) / 255.0) ** rng.uniform(0.7, 1.4)
    return _to_u8(x)


def lighting(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A linear brightness ramp across the image, or a soft-edged cast shadow."""
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    angle = rng.uniform(0, 2 * np.pi)
    # Signed distance along a random direction, scaled to about [-1, 1].
    t = ((xx - w / 2) * np.cos(angle) + (yy - h / 2) * np.sin(angle)) / (0.5 * max(h, w))
    if rng.random() < 0.5:
        gain = 1.0 + rng.uniform(0.15, 0.45) * t
    else:
        edge = rng.uniform(-0.6, 0.6)
        soft = rng.uniform(0.03, 0.3)
        gain = 1.0 - rng.uniform(0.25, 0.55) / (1.0 + np.exp(-(t - edge) / soft))
    return _to_u8(_as_float(image) * _broadcast(gain, image))


def gloss(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One to three specular highlights: bright elliptical Gaussian blobs or streaks."""
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    glow = np.zeros((h, w), np.float32)
    for _ in range(int(rng.integers(1, 4))):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        a = rng.uniform(0, np.pi)
        long_, short = rng.uniform(8, 0.5 * max(h, w)), rng.uniform(3, 25)
        u = (xx - cx) * np.cos(a) + (yy - cy) * np.sin(a)
        v = -(xx - cx) * np.sin(a) + (yy - cy) * np.cos(a)
        glow = np.maximum(glow, rng.uniform(0.4, 1.0) * np.exp(-0.5 * ((u / long_) ** 2
                                                                     + (v / short) ** 2)))
    x = _as_float(image)
    return _to_u8(x + (255.0 - x) * _broadcast(glow, image))


def grout(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Straight, regularly spaced grout lines across the whole image (one or two directions).

    Period 30-130 px, width 2-8 px, near-axis angle (±12°, a mildly tilted camera), lighter
    or darker than the tile, slightly blurred, with a one-sided shading edge half the time.
    """
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    lines = np.zeros((h, w), np.float32)
    base = rng.uniform(-12, 12) * np.pi / 180
    period = rng.uniform(30, 130)
    width = rng.uniform(2, 8)
    for k in range(1 if rng.random() < 0.3 else 2):
        a = base + k * np.pi / 2 + rng.uniform(-0.03, 0.03)
        d = xx * np.cos(a) + yy * np.sin(a) + rng.uniform(0, period)
        dist = np.abs((d % period) - period / 2)   # distance from the line centre
        lines = np.maximum(lines, np.clip(width / 2 + 0.5 - dist, 0, 1))
    lines = cv2.GaussianBlur(lines, (0, 0), rng.uniform(0.4, 1.2))
    x = _as_float(image)
    level = float(x.mean())
    target = np.clip(level + rng.choice([-1, 1]) * rng.uniform(25, 100), 0, 255)
    if image.ndim == 3:
        target = np.clip(target * rng.uniform(0.85, 1.15, size=3), 0, 255)
    alpha = rng.uniform(0.6, 1.0) * _broadcast(lines, image)
    return _to_u8(x * (1 - alpha) + target * alpha)


def speckle(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Terrazzo-like speckle: many small light and dark dots (1-3 px radius)."""
    h, w = image.shape[:2]
    dots = np.zeros((h, w), np.float32)
    n = int(rng.uniform(0.0005, 0.004) * h * w)
    for _ in range(n):
        cv2.circle(dots, (int(rng.integers(0, w)), int(rng.integers(0, h))),
                   int(rng.integers(1, 4)), float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1)),
                   -1)
    dots = cv2.GaussianBlur(dots, (0, 0), 0.6)
    return _to_u8(_as_float(image) + rng.uniform(30, 80) * _broadcast(dots, image))


def degrade(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Camera degradations: Gaussian or motion blur, sensor noise, JPEG compression."""
    x = image
    if rng.random() < 0.35:
        if rng.random() < 0.7:
            x = cv2.GaussianBlur(x, (0, 0), rng.uniform(0.4, 1.4))
        else:
            k = int(rng.integers(3, 7))
            kernel = np.zeros((k, k), np.float32)
            kernel[k // 2, :] = 1.0 / k
            rot = cv2.getRotationMatrix2D((k / 2 - 0.5, k / 2 - 0.5), rng.uniform(0, 180), 1)
            kernel = cv2.warpAffine(kernel, rot, (k, k))
            x = cv2.filter2D(x, -1, kernel / max(kernel.sum(), 1e-6))
    if rng.random() < 0.35:
        x = _to_u8(_as_float(x) + rng.normal(0, rng.uniform(2, 9), size=x.shape))
    if rng.random() < 0.4:
        ok, buf = cv2.imencode(".jpg", x, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(35, 92))])
        x = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if ok else x
    return x


def photo_augment(image: np.ndarray, mask: np.ndarray, rng: np.random.Generator, *,
                  scale: tuple[float, float] | None = None, grout_p: float = 0.0):
    """A random phone-photo version of ``image`` and its mask.

    ``scale`` (a range of factors) resizes both first, only for sets whose cracks are
    drawn thick enough to survive it; ``grout_p`` is the probability of synthetic grout.
    """
    if scale is not None:
        image, mask = rescale(image, mask, float(np.exp(rng.uniform(*np.log(scale)))))
    if rng.random() < 0.6:
        image = colour_cast(image, rng)
    if rng.random() < grout_p:
        image = grout(image, rng)
    if rng.random() < 0.4:
        image = lighting(image, rng)
    if rng.random() < 0.25:
        image = gloss(image, rng)
    if rng.random() < 0.1:
        image = speckle(image, rng)
    return degrade(image, rng), mask

"""The learned crack detector: a small encoder/decoder CNN run through OpenCV's ``cv2.dnn``.

The weights (``data/crack_net.onnx``, trained by ``tools/train_crack_net.py`` on the dev
splits of the shared crack datasets) ship inside the package; inference needs only OpenCV,
which eyehand already depends on. PyTorch is used for training only.
"""

from __future__ import annotations

import threading
from functools import lru_cache
from importlib import resources

import cv2
import numpy as np

#: The net downsamples four times by 2; inputs are padded to a multiple of this.
PAD_MULTIPLE = 16
#: Floor of the per-image standard deviation (gray levels / 255) used to normalise, so a
#: flat image is not amplified into noise.
MIN_STD = 4.0 / 255.0
WEIGHTS = "crack_net.onnx"

_lock = threading.Lock()


def preprocess(image: np.ndarray) -> np.ndarray:
    """Gray, in [0, 1], standardised per image (mean 0, standard deviation 1).

    Parameters
    ----------
    image : (H, W) uint8 gray or (H, W, 3) uint8 BGR ndarray

    Returns
    -------
    (H, W) float32 ndarray
        Standardising makes the net blind to exposure and contrast, so dark, low-contrast
        ferrite tiles and bright asphalt reach it on one scale. The standard deviation is
        floored at :data:`MIN_STD`.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or not (
        image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)
    ):
        raise ValueError(
            f"image must be (H, W) or (H, W, 3) uint8, got {image.shape} {image.dtype}"
        )
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    x = gray.astype(np.float32) / 255.0
    return (x - x.mean()) / max(float(x.std()), MIN_STD)


@lru_cache(maxsize=1)
def _net() -> cv2.dnn.Net:
    path = resources.files("eyehand.inspect") / "data" / WEIGHTS
    with resources.as_file(path) as onnx_path:
        return cv2.dnn.readNetFromONNX(str(onnx_path))


def learned_score_map(image: np.ndarray) -> np.ndarray:
    """Per-pixel crack/defect probability from the shipped CNN.

    Parameters
    ----------
    image : (H, W) uint8 gray or (H, W, 3) uint8 BGR ndarray
        Any size of at least 1x1; it is reflect-padded to a multiple of 16 for the net.

    Returns
    -------
    (H, W) float32 ndarray in [0, 1]

    Raises
    ------
    ValueError
        If ``image`` is not an 8-bit gray or BGR array.
    """
    x = preprocess(image)
    h, w = x.shape
    ph, pw = (-h) % PAD_MULTIPLE, (-w) % PAD_MULTIPLE
    if ph or pw:
        # Reflect needs pad < size; tiny images fall back to edge replication.
        mode = "reflect" if ph < h and pw < w else "edge"
        x = np.pad(x, ((0, ph), (0, pw)), mode=mode)
    blob = x[None, None]
    # One cv2.dnn.Net is not safe to call from two threads at once.
    with _lock:
        net = _net()
        net.setInput(blob)
        logits = net.forward()
    logits = logits.reshape(x.shape)[:h, :w]
    return (1.0 / (1.0 + np.exp(-logits))).astype(np.float32)

"""Image similarity: mean squared error and peak signal-to-noise ratio.

PSNR follows the source thesis: ``PSNR = 10 log10(R^2 / MSE)`` with ``R`` the maximal
variation of the input image data.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["mse", "psnr"]


def _pair(a, b):
    a = np.asarray(a)
    b = np.asarray(b)
    if a.shape != b.shape:
        raise ValueError(f"a and b must have the same shape, got {a.shape} and {b.shape}")
    if a.size == 0:
        raise ValueError(f"a and b are empty, got shape {a.shape}")
    for name, arr in (("a", a), ("b", b)):
        if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_) or np.iscomplexobj(arr):
            raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    return a, b


def mse(a, b) -> float:
    """Mean squared error over all pixels and channels.

    Parameters
    ----------
    a, b : ndarray of the same shape
        Any real dtype; the difference is taken in float64 (no uint8 wrap-around).

    Returns
    -------
    float
        ``mean((a - b)^2)``.

    Raises
    ------
    ValueError
        Shapes differ (the message gives both) or the arrays are empty.
    """
    a, b = _pair(a, b)
    if a.dtype == b.dtype == np.uint8:
        # OpenCV sums squared uint8 differences exactly (in double), without temporaries.
        return float(cv2.norm(a, b, cv2.NORM_L2SQR)) / a.size
    diff = a.astype(np.float64) - b.astype(np.float64)
    return float(np.mean(diff * diff))


def psnr(a, b, data_range=None) -> float:
    """Peak signal-to-noise ratio of `b` against the reference `a`, in dB.

    Parameters
    ----------
    a : ndarray
        The reference image.
    b : ndarray, same shape as `a`
        The image under test.
    data_range : float, optional
        ``R``, the maximal variation of the image data. If None: for an unsigned integer
        dtype of `a` its maximum (255 for uint8, 65535 for uint16); for a signed integer
        dtype ``max - min`` of the dtype; for bool 1; for floats the observed range
        ``a.max() - a.min()`` of the reference. (scikit-image instead assumes 1 for
        non-negative floats and ``dtype max`` for non-negative signed data.)

    Returns
    -------
    float
        ``10 log10(R^2 / MSE)``; ``inf`` when the images are identical.

    Raises
    ------
    ValueError
        Shapes differ, or ``R`` is not positive (e.g. a constant float reference with no
        `data_range` given).

    References
    ----------
    .. [1] https://en.wikipedia.org/wiki/Peak_signal-to-noise_ratio
    """
    a, b = _pair(a, b)
    if data_range is None:
        if a.dtype == np.bool_:
            data_range = 1.0
        elif np.issubdtype(a.dtype, np.unsignedinteger):
            data_range = float(np.iinfo(a.dtype).max)
        elif np.issubdtype(a.dtype, np.integer):
            info = np.iinfo(a.dtype)
            data_range = float(info.max) - float(info.min)
        else:
            data_range = float(np.max(a)) - float(np.min(a))
    data_range = float(data_range)
    if not data_range > 0:
        raise ValueError(f"data_range must be positive, got {data_range} (pass data_range for a constant float reference)")
    err = mse(a, b)
    if err == 0.0:
        return math.inf
    return 10.0 * math.log10(data_range * data_range / err)

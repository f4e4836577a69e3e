"""Image validation and gray conversion.

:func:`check_image` is the single input check used at the public boundary of every vision
function, so bad input fails early with a message that names the argument.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["check_image", "to_gray", "to_bgr"]


def check_image(
    image,
    name: str = "image",
    *,
    ndim=(2, 3),
    channels=(1, 3, 4),
    dtype=None,
) -> np.ndarray:
    """Validate an image array and return it as an ndarray (not copied).

    Parameters
    ----------
    image : array_like
        The candidate image, ``(H, W)`` or ``(H, W, C)``.
    name : str
        The argument's name, used in error messages.
    ndim : int or tuple of int
        Allowed numbers of dimensions.
    channels : tuple of int
        Allowed channel counts ``C`` when the image is 3-D.
    dtype : dtype or tuple of dtypes, optional
        Allowed dtypes; any real numeric or bool dtype if None.

    Returns
    -------
    image : ndarray
        The same data, ``np.asarray(image)``.

    Raises
    ------
    TypeError
        Not an array of numbers, or a dtype outside `dtype`.
    ValueError
        Wrong number of dimensions or channels, or an empty image.
    """
    if image is None or isinstance(image, (str, bytes)):
        raise TypeError(f"{name} must be a numpy array, got {type(image).__name__}")
    arr = image if isinstance(image, np.ndarray) else np.asarray(image)
    # dtype.kind: b bool, i signed, u unsigned, f float (cheap enough for per-frame calls).
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if dtype is not None:
        allowed = dtype if isinstance(dtype, (tuple, list)) else (dtype,)
        if not any(arr.dtype == d for d in allowed):
            names = " or ".join(str(np.dtype(d)) for d in allowed)
            raise TypeError(f"{name} must have dtype {names}, got {arr.dtype}")
    ndims = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if arr.ndim not in ndims:
        shapes = {2: "(H, W)", 3: "(H, W, C)"}
        expected = " or ".join(shapes.get(d, f"{d}-D") for d in ndims)
        raise ValueError(f"{name} must be a {expected} array, got shape {arr.shape}")
    if arr.ndim == 3 and arr.shape[2] not in channels:
        raise ValueError(f"{name} must have {' or '.join(map(str, channels))} channels, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty, got shape {arr.shape}")
    return arr


def to_gray(image) -> np.ndarray:
    """Convert a gray, BGR or BGRA image to gray.

    Parameters
    ----------
    image : (H, W), (H, W, 1), (H, W, 3) BGR or (H, W, 4) BGRA uint8 ndarray

    Returns
    -------
    gray : (H, W) uint8 ndarray
        ``round(0.299 R + 0.587 G + 0.114 B)`` (ITU-R BT.601, as ``cv2.COLOR_BGR2GRAY``);
        alpha is ignored. A 2-D input is returned unchanged, not copied.
    """
    image = check_image(image, dtype=np.uint8)
    if image.ndim == 2:
        return image
    if image.shape[2] == 1:
        return image[:, :, 0]
    code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
    return cv2.cvtColor(image, code)


def to_bgr(image) -> np.ndarray:
    """Convert a gray, BGR or BGRA image to 3-channel BGR (for drawing annotations).

    Parameters
    ----------
    image : (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) uint8 ndarray

    Returns
    -------
    bgr : (H, W, 3) uint8 ndarray
        A new array; alpha is dropped.
    """
    image = check_image(image, dtype=np.uint8)
    if image.ndim == 2 or image.shape[2] == 1:
        return cv2.cvtColor(image.reshape(image.shape[:2]), cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image.copy()

"""Loading images from disk or bytes, refusing bad files with one clear reason each.

Every failure is an :class:`ImageError` naming the file and the reason: a missing file, a
directory, unreadable permissions, an empty file, data that is not an image, a truncated
JPEG or PNG, or a header that claims more pixels than ``max_pixels`` (a decompression
bomb). The checks read only the file's structure (markers and chunk headers), so the pixels
are decoded exactly once, by OpenCV, and only after the file has passed them. Damage inside
the data is reported by the decoders on the C stderr; that is captured during the decode
(never shown to the user) and a warning that means missing pixels becomes an ImageError
``corrupt <format> (decoder: <its words>)``.

Conversions, applied in this order after decoding:

- 16-bit samples are scaled to 8 bits by ``>> 8`` (the full 16-bit range maps to the full
  8-bit range, as ``cv2.IMREAD_COLOR`` and Pillow do), not stretched to the data's range,
  so absolute brightness is kept.
- An alpha channel is composited on white: fully transparent pixels become white rather
  than whatever colour the encoder left under them.
- Palette images are expanded to BGR.
- ``reduce`` shrinks by an integer factor: JPEGs are decoded at reduced size by libjpeg's
  DCT scaling (``cv2.IMREAD_REDUCED_*``); other formats are decoded in full and resized
  with ``cv2.INTER_AREA`` to the same size, ``ceil(W / reduce) x ceil(H / reduce)``.
- The EXIF orientation tag (JPEG APP1, PNG ``eXIf``, TIFF/WebP via Pillow) is applied, so
  the array is upright as a viewer would show it.
- ``as_gray`` returns one channel; for a JPEG this is its decoded luma plane, for other
  formats ``cv2.cvtColor(..., COLOR_BGR2GRAY)``.
"""

from __future__ import annotations

import io as _io
import math
import os
import re
import stat
import warnings

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from eyehand.vision._stderr import captured_stderr as _captured_stderr

__all__ = ["ImageError", "load_image", "decode_image", "REDUCE_FACTORS"]

REDUCE_FACTORS = (1, 2, 4, 8)

_JPEG_FLAGS = {
    (False, 1): cv2.IMREAD_COLOR,
    (False, 2): cv2.IMREAD_REDUCED_COLOR_2,
    (False, 4): cv2.IMREAD_REDUCED_COLOR_4,
    (False, 8): cv2.IMREAD_REDUCED_COLOR_8,
    (True, 1): cv2.IMREAD_GRAYSCALE,
    (True, 2): cv2.IMREAD_REDUCED_GRAYSCALE_2,
    (True, 4): cv2.IMREAD_REDUCED_GRAYSCALE_4,
    (True, 8): cv2.IMREAD_REDUCED_GRAYSCALE_8,
}

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# Inside JPEG entropy-coded data a 0xFF byte is always followed by 0x00 (stuffing) or a
# restart marker 0xD0-0xD7; anything else after 0xFF is the next marker.
_JPEG_MARKER = re.compile(rb"\xff[^\x00\xd0-\xd7\xff]")
# Start-of-frame markers carry the image size (0xC4 DHT, 0xC8 JPG, 0xCC DAC are not frames).
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
_EXIF_ORIENTATION = 0x0112
# Signatures of other formats, to tell "truncated or corrupt TIFF" from "not an image"
# when Pillow cannot read a header.
_MAGIC = (
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"BM", "BMP"),
    (b"GIF87a", "GIF"),
    (b"GIF89a", "GIF"),
    (b"\x00\x00\x00\x0cjP  \r\n\x87\n", "JPEG 2000"),
    (b"\xff\x4f\xff\x51", "JPEG 2000"),
)


class ImageError(ValueError):
    """A file or buffer that cannot be loaded as an image.

    Attributes
    ----------
    path : str
        The file (or the name given to :func:`decode_image`).
    reason : str
        What is wrong with it, one short phrase.
    """

    def __init__(self, path, reason: str):
        self.path = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")

    def __reduce__(self):
        # The default pickling passes only the message to __init__; process pools need this.
        return (type(self), (self.path, self.reason))


def load_image(path, *, as_gray: bool = False, max_pixels: int = 100_000_000, reduce: int = 1) -> np.ndarray:
    """Load an image file as an 8-bit BGR (or gray) array.

    Parameters
    ----------
    path : str or os.PathLike
        The image file (JPEG, PNG, TIFF, BMP, WebP, ... anything OpenCV or Pillow decodes).
    as_gray : bool
        Return one channel instead of three.
    max_pixels : int
        Refuse images whose header claims more than this many pixels, before decoding.
    reduce : {1, 2, 4, 8}
        Shrink factor; JPEGs are decoded directly at the reduced size (fast).

    Returns
    -------
    image : (H, W, 3) uint8 ndarray (BGR), or (H, W) uint8 ndarray if `as_gray`
        Upright (EXIF orientation applied), alpha composited on white.

    Raises
    ------
    ImageError
        The file is missing, a directory, unreadable, empty, not an image, truncated,
        corrupt, or larger than `max_pixels`.
    ValueError
        `reduce` or `max_pixels` is invalid.
    """
    _check_options(max_pixels, reduce)
    name = os.fspath(path)
    try:
        st = os.stat(name)
    except FileNotFoundError:
        raise ImageError(name, "no such file") from None
    except NotADirectoryError:
        raise ImageError(name, "no such file (a parent is not a directory)") from None
    except PermissionError:
        raise ImageError(name, "permission denied") from None
    except OSError as err:
        raise ImageError(name, f"cannot access file: {err.strerror or err}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ImageError(name, "is a directory, not an image file")
    if not stat.S_ISREG(st.st_mode):
        raise ImageError(name, "not a regular file")
    if st.st_size == 0:
        raise ImageError(name, "empty file (0 bytes)")
    try:
        with open(name, "rb") as f:
            data = f.read()
    except PermissionError:
        raise ImageError(name, "permission denied") from None
    except OSError as err:
        raise ImageError(name, f"cannot read file: {err.strerror or err}") from None
    return decode_image(data, name, as_gray=as_gray, max_pixels=max_pixels, reduce=reduce)


def decode_image(
    data: bytes, name: str = "<bytes>", *, as_gray: bool = False, max_pixels: int = 100_000_000, reduce: int = 1
) -> np.ndarray:
    """Decode an encoded image held in memory; same checks and result as :func:`load_image`.

    Parameters
    ----------
    data : bytes-like
        The encoded file contents.
    name : str
        Used as :attr:`ImageError.path` in error messages.
    as_gray, max_pixels, reduce
        As for :func:`load_image`.

    Returns
    -------
    image : (H, W, 3) or (H, W) uint8 ndarray
    """
    _check_options(max_pixels, reduce)
    as_gray = bool(as_gray)
    data = bytes(data) if not isinstance(data, bytes) else data
    if not data:
        raise ImageError(name, "empty file (0 bytes)")

    if data.startswith(b"\xff\xd8\xff"):
        fmt = "JPEG"
        width, height, exif = _scan_jpeg(data, name)
    elif data.startswith(_PNG_SIGNATURE):
        fmt = "PNG"
        width, height, exif = _scan_png(data, name)
    else:
        fmt, width, height, exif = _probe_with_pillow(data, name, max_pixels)

    if width <= 0 or height <= 0:
        raise ImageError(name, f"corrupt {fmt}: header gives size {width}x{height}")
    if width * height > max_pixels:
        raise ImageError(
            name,
            f"refusing to decode {width}x{height} = {width * height / 1e6:.0f} MP "
            f"(possible decompression bomb; limit max_pixels = {max_pixels / 1e6:g} MP)",
        )

    buf = np.frombuffer(data, dtype=np.uint8)
    if fmt == "JPEG":
        image, messages = _cv2_decode(buf, _JPEG_FLAGS[(as_gray, reduce)] | cv2.IMREAD_IGNORE_ORIENTATION)
        if image is None:
            raise ImageError(name, "corrupt JPEG data (decoder failed)")
    else:
        # IMREAD_UNCHANGED keeps 16-bit depth and alpha so we convert them as documented,
        # and it ignores EXIF orientation, which we apply ourselves for every format.
        image, messages = _cv2_decode(buf, cv2.IMREAD_UNCHANGED)
    damage = _damage(fmt, messages)
    if damage:
        # A half-decoded image must not be inspected as if whole.
        raise ImageError(name, f"corrupt {fmt} (decoder: {damage})")
    if fmt != "JPEG":
        if image is None:
            image = _decode_with_pillow(data, name, fmt)
        image = _to_uint8_bgr(image, name)
        if reduce != 1:
            size = (math.ceil(image.shape[1] / reduce), math.ceil(image.shape[0] / reduce))
            image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        if as_gray:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)

    orientation = _orientation(exif)
    if orientation != 1:
        image = apply_exif_orientation(image, orientation)
    return image


def apply_exif_orientation(image: np.ndarray, orientation: int) -> np.ndarray:
    """Turn an image stored with EXIF ``Orientation`` tag value 1-8 upright.

    Parameters
    ----------
    image : (H, W) or (H, W, C) ndarray
    orientation : int
        The tag value; 1 means already upright, other invalid values are ignored.

    Returns
    -------
    image : ndarray, contiguous, (W, H[, C]) for orientations 5-8
    """
    ops = {
        2: lambda a: cv2.flip(a, 1),
        3: lambda a: cv2.rotate(a, cv2.ROTATE_180),
        4: lambda a: cv2.flip(a, 0),
        5: lambda a: cv2.transpose(a),
        6: lambda a: cv2.rotate(a, cv2.ROTATE_90_CLOCKWISE),
        7: lambda a: cv2.rotate(cv2.transpose(a), cv2.ROTATE_180),
        8: lambda a: cv2.rotate(a, cv2.ROTATE_90_COUNTERCLOCKWISE),
    }
    op = ops.get(int(orientation))
    return np.ascontiguousarray(op(image)) if op else image


def _check_options(max_pixels, reduce):
    if reduce not in REDUCE_FACTORS:
        raise ValueError(f"reduce must be one of {REDUCE_FACTORS}, got {reduce!r}")
    if not (isinstance(max_pixels, (int, np.integer)) and max_pixels > 0):
        raise ValueError(f"max_pixels must be a positive integer, got {max_pixels!r}")


def _scan_jpeg(data: bytes, name: str):
    """Walk the JPEG marker segments to the end-of-image marker.

    Returns (width, height, exif_payload_or_None); raises ImageError if the stream stops
    before EOI (a truncated file) or the marker structure is broken.
    """
    n = len(data)
    pos = 2
    width = height = None
    exif = None
    truncated = ImageError(name, "truncated JPEG (file ends before the end-of-image marker)")
    while True:
        if pos >= n:
            raise truncated
        if data[pos] != 0xFF:
            raise ImageError(name, f"corrupt JPEG: expected a marker at byte {pos}")
        while pos < n and data[pos] == 0xFF:  # fill bytes may precede any marker
            pos += 1
        if pos >= n:
            raise truncated
        marker = data[pos]
        pos += 1
        if marker == 0xD9:  # EOI; anything after it (some cameras append data) is ignored
            break
        if 0xD0 <= marker <= 0xD7 or marker == 0x01:  # stand-alone markers, no length
            continue
        if pos + 2 > n:
            raise truncated
        length = int.from_bytes(data[pos : pos + 2], "big")
        if length < 2:
            raise ImageError(name, f"corrupt JPEG: segment length {length} at byte {pos}")
        end = pos + length
        if end > n:
            raise truncated
        if marker in _JPEG_SOF and length >= 7:
            height = int.from_bytes(data[pos + 3 : pos + 5], "big")
            width = int.from_bytes(data[pos + 5 : pos + 7], "big")
        elif marker == 0xE1 and exif is None and data[pos + 2 : pos + 8] == b"Exif\x00\x00":
            exif = data[pos + 2 : end]
        pos = end
        if marker == 0xDA:  # start of scan: skip the entropy-coded data to the next marker
            if width is None:
                raise ImageError(name, "corrupt JPEG: image data before the frame header")
            match = _JPEG_MARKER.search(data, pos)
            if match is None:
                raise truncated
            pos = match.start()
    if width is None:
        raise ImageError(name, "corrupt JPEG: no frame header")
    return width, height, exif


def _scan_png(data: bytes, name: str):
    """Walk the PNG chunks to IEND. Returns (width, height, exif_payload_or_None)."""
    n = len(data)
    pos = len(_PNG_SIGNATURE)
    width = height = None
    exif = None
    while True:
        if pos + 8 > n:
            raise ImageError(name, "truncated PNG (file ends before the IEND chunk)")
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        end = pos + 12 + length  # length, type, data, CRC
        if end > n:
            raise ImageError(name, "truncated PNG (file ends inside a chunk)")
        if kind == b"IHDR":
            if length < 13:
                raise ImageError(name, "corrupt PNG: short IHDR chunk")
            width = int.from_bytes(data[pos + 8 : pos + 12], "big")
            height = int.from_bytes(data[pos + 12 : pos + 16], "big")
        elif width is None:
            raise ImageError(name, "corrupt PNG: first chunk is not IHDR")
        elif kind == b"eXIf":
            exif = data[pos + 8 : pos + 8 + length]
        elif kind == b"IEND":
            break
        pos = end
    return width, height, exif


def _probe_with_pillow(data: bytes, name: str, max_pixels: int):
    """Identify another format from its header (Pillow's open is lazy: no pixels decoded)."""
    try:
        with warnings.catch_warnings():
            # Pillow warns about large images and damaged EXIF; we report, not warn.
            warnings.simplefilter("ignore")
            with Image.open(_io.BytesIO(data)) as im:
                width, height = im.size
                exif = im.getexif()
                return im.format or "image", width, height, exif
    except Image.DecompressionBombError:
        # Pillow's own guard fired (above 2 * Image.MAX_IMAGE_PIXELS): far beyond any sane limit.
        raise ImageError(
            name,
            f"refusing to decode: header claims more than {2 * Image.MAX_IMAGE_PIXELS / 1e6:.0f} MP "
            f"(possible decompression bomb; limit max_pixels = {max_pixels / 1e6:g} MP)",
        ) from None
    except UnidentifiedImageError:
        fmt = _format_from_magic(data)
        if fmt:
            raise ImageError(name, f"truncated or corrupt {fmt} (header unreadable)") from None
        raise ImageError(name, "not an image (unrecognised file format)") from None
    except (OSError, SyntaxError, ValueError) as err:
        fmt = _format_from_magic(data) or "image"
        raise ImageError(name, f"truncated or corrupt {fmt} ({err})") from None


def _format_from_magic(data: bytes):
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "WebP"
    for magic, fmt in _MAGIC:
        if data.startswith(magic):
            return fmt
    return None


def _cv2_decode(buf: np.ndarray, flags: int):
    """``cv2.imdecode`` with its own logger silenced and the decoders' stderr captured;
    returns ``(image or None, decoder lines)``."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        return _captured_stderr(_imdecode, buf, flags)
    finally:
        cv2.utils.logging.setLogLevel(level)


def _imdecode(buf: np.ndarray, flags: int):
    try:
        return cv2.imdecode(buf, flags)
    except cv2.error:
        return None


def _damage(fmt: str, messages: list[str]) -> str | None:
    """The decoder's words when they say the pixels are damaged, else None.

    libjpeg's warnings are about the compressed data (``Corrupt JPEG data: ...``,
    ``Premature end of JPEG file``, ``Invalid SOS parameters ...``): the missing part is
    filled in grey, so the image is damaged; only its ``Warning: ...`` lines (an unknown
    JFIF revision, a thumbnail size) and an unknown Adobe transform code concern metadata.
    libpng warns about ancillary chunks (colour profiles, text) too, which leave the
    pixels whole; only its words about IDAT, the image data, mean damage. libtiff and
    Pillow (other formats) say ``error``, ``truncated`` or ``corrupt`` when data is missing.
    """
    if fmt == "JPEG":
        bad = [m for m in messages if not m.startswith(("Warning:", "Unknown Adobe"))]
    elif fmt == "PNG":
        bad = [m for m in messages if "IDAT" in m]
    else:
        bad = [m for m in messages if re.search(r"error|truncat|corrupt", m, re.IGNORECASE)]
    return "; ".join(bad) if bad else None


def _decode_with_pillow(data: bytes, name: str, fmt: str) -> np.ndarray:
    """Fallback for formats OpenCV does not decode (e.g. GIF, some TIFF compressions)."""

    def decode():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")  # Pillow's warnings become words we judge
            try:
                with Image.open(_io.BytesIO(data)) as im:
                    im.load()
                    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                        image = np.asarray(im).astype(np.uint16)
                    else:
                        image = cv2.cvtColor(np.asarray(im.convert("RGBA")), cv2.COLOR_RGBA2BGRA)
            except Exception as err:  # Pillow raises many kinds for damaged data
                image = err
        return image, [str(w.message) for w in caught]

    (image, warned), printed = _captured_stderr(decode)
    if isinstance(image, Exception):
        raise ImageError(name, f"truncated or corrupt {fmt} data ({image})")
    damage = _damage(fmt, warned + printed)
    if damage:
        raise ImageError(name, f"corrupt {fmt} (decoder: {damage})")
    return image


def _to_uint8_bgr(image: np.ndarray, name: str) -> np.ndarray:
    if image.dtype == np.uint16:
        image = (image >> 8).astype(np.uint8)
    elif image.dtype != np.uint8:
        raise ImageError(name, f"unsupported sample type {image.dtype} (expected 8 or 16 bit)")
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    channels = image.shape[2]
    if channels == 1:
        return cv2.cvtColor(image[:, :, 0], cv2.COLOR_GRAY2BGR)
    if channels == 2:  # gray + alpha
        image = cv2.cvtColor(image[:, :, 0], cv2.COLOR_GRAY2BGR), image[:, :, 1]
        return _over_white(*image)
    if channels == 3:
        return image
    if channels == 4:
        return _over_white(image[:, :, :3], image[:, :, 3])
    raise ImageError(name, f"unsupported number of channels: {channels}")


def _over_white(bgr: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Composite on white: out = (c * a + 255 * (255 - a)) / 255, rounded."""
    a = alpha.astype(np.uint16)[:, :, None]
    out = bgr.astype(np.uint16) * a + 255 * (255 - a) + 127
    return (out // 255).astype(np.uint8)


def _orientation(exif) -> int:
    if exif is None:
        return 1
    if isinstance(exif, (bytes, bytearray)):
        parsed = Image.Exif()
        try:
            parsed.load(bytes(exif))
        except Exception:  # a damaged EXIF block must not make a good image unreadable
            return 1
        exif = parsed
    try:
        value = int(exif.get(_EXIF_ORIENTATION, 1))
    except (TypeError, ValueError):
        return 1
    return value if 1 <= value <= 8 else 1

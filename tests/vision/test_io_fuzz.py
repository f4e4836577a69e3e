"""Fuzzing load_image: random bytes and mutated JPEG/PNG/TIFF files either load as an
8-bit BGR array or raise ImageError, and never print on stderr.

CI runs a fixed, seeded subset (``FUZZ``); ``bench/fuzz.py`` runs the same checks with
10 000+ examples each (its ``TARGETS`` are the dict at the bottom).
"""

from __future__ import annotations

import io
import os
import tempfile

import cv2
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from eyehand.vision.io import ImageError, load_image

# derandomize: the same examples on every run, so CI cannot fail by luck. The counts keep
# the image targets to a few seconds together.
FUZZ = settings(derandomize=True, max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])

_SCRATCH = tempfile.mkdtemp(prefix="eyehand-fuzz-")


def _seed_files() -> dict[str, bytes]:
    """Small valid files of each kind the loader has a separate path for."""
    rng = np.random.default_rng(0)
    bgr = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    gray16 = rng.integers(0, 65536, (20, 28), dtype=np.uint16)
    bgra = np.dstack([bgr, rng.integers(0, 256, (24, 32), dtype=np.uint8)])
    files = {
        "jpeg": cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 80])[1].tobytes(),
        "jpeg_progressive": cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])[1].tobytes(),
        "png": cv2.imencode(".png", bgr)[1].tobytes(),
        "png16": cv2.imencode(".png", gray16)[1].tobytes(),
        "png_alpha": cv2.imencode(".png", bgra)[1].tobytes(),
        "tiff": cv2.imencode(".tiff", bgr)[1].tobytes(),
    }
    buf = io.BytesIO()
    Image.fromarray(bgr[:, :, ::-1]).save(buf, "TIFF", compression="tiff_lzw")
    files["tiff_lzw"] = buf.getvalue()
    return files


SEEDS = _seed_files()


@st.composite
def mutated_files(draw):
    """A valid file with a few byte-level edits: flips, overwrites, inserts, deletes, cuts."""
    data = bytearray(SEEDS[draw(st.sampled_from(sorted(SEEDS)))])
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(("flip", "set", "insert", "delete", "truncate", "repeat")))
        at = draw(st.integers(0, len(data) - 1)) if data else 0
        if op == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and data:
            data[at] = draw(st.sampled_from((0x00, 0xFF, 0xD9, 0xD8, 0x7F, draw(st.integers(0, 255)))))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete":
            del data[at:at + draw(st.integers(1, 16))]
        elif op == "truncate":
            del data[at:]
        elif op == "repeat":
            data[at:at] = data[at:at + draw(st.integers(1, 64))]
    return bytes(data)


# Random bytes, some behind a real signature so the format-specific paths are reached.
MAGICS = (b"", b"\xff\xd8\xff", b"\x89PNG\r\n\x1a\n", b"II*\x00", b"MM\x00*", b"BM", b"GIF89a", b"RIFF")
random_files = st.builds(lambda magic, body: magic + body, st.sampled_from(MAGICS), st.binary(max_size=600))


def _stderr_during(fn):
    """Run ``fn`` with file descriptor 2 captured; return (result or exception, text)."""
    with tempfile.TemporaryFile() as sink:
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            try:
                outcome = fn()
            except Exception as exc:  # returned to the caller, which judges it
                outcome = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        return outcome, sink.read().decode("utf-8", "replace")


def check_load_image(data: bytes) -> None:
    path = os.path.join(_SCRATCH, "fuzz.img")
    with open(path, "wb") as f:
        f.write(data)
    outcome, err = _stderr_during(lambda: load_image(path))
    assert err == "", f"decoder printed on stderr: {err!r}"
    if isinstance(outcome, Exception):
        assert isinstance(outcome, ImageError), f"{type(outcome).__name__}: {outcome}"
        assert outcome.reason and outcome.path == path
        return
    assert outcome.dtype == np.uint8 and outcome.ndim == 3 and outcome.shape[2] == 3
    assert outcome.shape[0] > 0 and outcome.shape[1] > 0


def check_load_image_gray_reduced(data: bytes) -> None:
    """The other decode path (JPEG DCT scaling, luma plane) on the same inputs."""
    path = os.path.join(_SCRATCH, "fuzz_gray.img")
    with open(path, "wb") as f:
        f.write(data)
    outcome, err = _stderr_during(lambda: load_image(path, as_gray=True, reduce=2))
    assert err == "", f"decoder printed on stderr: {err!r}"
    if isinstance(outcome, Exception):
        assert isinstance(outcome, ImageError), f"{type(outcome).__name__}: {outcome}"
        return
    assert outcome.dtype == np.uint8 and outcome.ndim == 2 and outcome.size > 0


@FUZZ
@given(random_files)
def test_fuzz_load_image_random_bytes(data):
    check_load_image(data)


@FUZZ
@given(mutated_files())
def test_fuzz_load_image_mutated_files(data):
    check_load_image(data)


@FUZZ
@given(mutated_files())
def test_fuzz_load_image_gray_reduced_mutated(data):
    check_load_image_gray_reduced(data)


def test_seed_files_are_valid():
    # The mutations start from files that load; otherwise the fuzzing tests only errors.
    for kind, data in SEEDS.items():
        check_load_image(data)
        path = os.path.join(_SCRATCH, "seed.img")
        with open(path, "wb") as f:
            f.write(data)
        assert load_image(path).shape[:2] in ((24, 32), (20, 28)), kind


TARGETS = {
    "load_image: random bytes": (random_files, check_load_image),
    "load_image: mutated JPEG/PNG/TIFF": (mutated_files(), check_load_image),
    "load_image(as_gray, reduce=2): mutated": (mutated_files(), check_load_image_gray_reduced),
}

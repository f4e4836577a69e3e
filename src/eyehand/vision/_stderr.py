"""Capture what C libraries print on file descriptor 2 during one call.

libjpeg, libpng and libtiff report damaged data by printing to the C stderr, bypassing
OpenCV's logger and Python's ``sys.stderr``; :func:`captured_stderr` returns those words
to the caller instead of the user's terminal.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading

_STDERR_FD = 2
_capture_lock = threading.Lock()
_scratch = {}  # pid -> fd of an anonymous file that receives the decoders' stderr


def _scratch_fd() -> int:
    # One per process: a process pool's spawned or forked children each open their own.
    fd = _scratch.get(os.getpid())
    if fd is None:
        if hasattr(os, "memfd_create"):
            fd = os.memfd_create("eyehand-decoder-stderr", getattr(os, "MFD_CLOEXEC", 0))
        else:
            handle = tempfile.TemporaryFile()
            fd = os.dup(handle.fileno())
            handle.close()
        _scratch[os.getpid()] = fd
    return fd


def captured_stderr(fn, *args):
    """Call ``fn(*args)`` with the C-level stderr captured; return ``(result, lines)``.

    libjpeg, libpng and libtiff report damaged data by printing to file descriptor 2,
    bypassing OpenCV's logger and Python, and often still return an image. Descriptor 2
    is pointed at a scratch file for the call, so their words come back to the caller,
    which decides what they mean, and the user's terminal stays clean. The swap costs a
    handful of system calls against milliseconds of decoding.
    """
    with _capture_lock:  # fd 2 is process-wide: one decode at a time swaps it
        try:
            scratch = _scratch_fd()
            saved = os.dup(_STDERR_FD)
        except OSError:  # no stderr to swap (fd 2 closed): run as is
            return fn(*args), []
        if sys.stderr is not None:
            sys.stderr.flush()  # Python's pending output goes where it was meant to
        os.ftruncate(scratch, 0)
        os.lseek(scratch, 0, os.SEEK_SET)
        os.dup2(scratch, _STDERR_FD)
        try:
            result = fn(*args)
        finally:
            os.dup2(saved, _STDERR_FD)
            os.close(saved)
        size = os.lseek(scratch, 0, os.SEEK_CUR)
        os.lseek(scratch, 0, os.SEEK_SET)
        text = os.read(scratch, size).decode("utf-8", "replace") if size else ""
    return result, [line.strip() for line in text.splitlines() if line.strip()]

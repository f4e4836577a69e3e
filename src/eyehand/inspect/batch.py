"""Inspect many images into one output folder, writing each result as it finishes.

:func:`collect_inputs` turns files, globs and directories into a list of image paths and
a list of input problems; :func:`run_batch` yields one result dict per image (in the order
they finish) after writing its annotated image and mask, using a process pool when
``workers > 1``. The caller appends each dict to ``results.jsonl`` and writes the reports.
"""

from __future__ import annotations

import glob
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Iterable, Iterator

from eyehand.inspect.pipeline import InspectConfig, inspect_path
from eyehand.inspect.report import write_image_outputs
from eyehand.vision.io import ImageError, load_image

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".jp2"}


def collect_inputs(specs: Iterable[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Expand files, globs and directories.

    Returns ``(paths, problems)``: image paths in a stable order without duplicates, and
    ``(input, reason)`` for inputs that name nothing to inspect.
    """
    paths, problems, seen = [], [], set()

    def add(p: str):
        key = os.path.abspath(p)
        if key not in seen:
            seen.add(key)
            paths.append(p)

    for spec in specs:
        if os.path.isdir(spec):
            found = sorted(str(p) for p in Path(spec).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
            if not found:
                problems.append((spec, "directory contains no images"))
            for p in found:
                add(p)
        elif os.path.lexists(spec):
            add(spec)
        elif glob.has_magic(spec):
            found = sorted(glob.glob(spec))
            if not found:
                problems.append((spec, "pattern matches no files"))
            for p in found:
                if os.path.isdir(p):
                    problems.append((p, "is a directory (matched by a pattern); name it directly to inspect its images"))
                else:
                    add(p)
        else:
            problems.append((spec, "no such file or directory"))
    return paths, problems


def unique_stems(paths: list[str]) -> dict[str, str]:
    """A distinct output stem per path (``wall``, ``wall_2``, ... for repeated names)."""
    stems, used = {}, set()
    for p in paths:
        base = Path(p).stem or "image"
        stem, k = base, 2
        while stem in used:
            stem = f"{base}_{k}"
            k += 1
        used.add(stem)
        stems[p] = stem
    return stems


def process_one(path: str, config: InspectConfig, out_dir: str, stem: str) -> dict:
    """Inspect one file and write its annotated image and mask; return its report entry."""
    result = inspect_path(path, config)
    if result.status == "ok":
        try:
            scale_back = load_image(path)  # annotate at the photo's own size
        except ImageError:
            scale_back = None
        if scale_back is not None:
            write_image_outputs(Path(out_dir), stem, scale_back, result)
    return result.to_dict()


def run_batch(paths: list[str], config: InspectConfig, out_dir: Path, stems: dict[str, str], workers: int = 1) -> Iterator[dict]:
    """Yield each image's report entry as soon as it is finished."""
    if workers <= 1 or len(paths) <= 1:
        for p in paths:
            yield process_one(p, config, str(out_dir), stems[p])
        return
    # spawn, not fork: a child forked after OpenCV started its thread pool can deadlock.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(process_one, p, config, str(out_dir), stems[p]): p for p in paths}
        for fut in as_completed(futures):
            p = futures[fut]
            try:
                yield fut.result()
            except Exception as exc:  # a worker died (e.g. out of memory): report, go on
                yield {"path": p, "status": "error", "error": f"worker failed: {exc}", "tiles": [], "grid": None}

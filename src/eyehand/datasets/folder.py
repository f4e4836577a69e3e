"""Folder-pairs datasets: ``images/`` and ``masks/`` paired by file stem.

A dataset folder holds ``images/<stem>.<ext>`` and ``masks/<stem>.<ext>`` (8-bit masks,
255 = defect, 0 = background; anti-aliased masks are thresholded at 128) and optionally a
``labels.csv`` with a ``stem`` column and a ``class`` column. Nothing is dropped silently:
every file that cannot be used (no partner, partner of another size, unreadable header,
duplicate stem) becomes a :class:`DatasetProblem` that names it.

The dev/test split is a pure function of the stem (:func:`split_of`), so it is the same on
every machine and for every copy of a dataset; ``docs/splits.md`` records it.
"""

from __future__ import annotations

import csv
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from eyehand.vision.io import ImageError, load_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
SPLITS = ("all", "dev", "test")
#: One stem in ``TEST_MODULUS`` goes to the held-out test split (about a third).
TEST_MODULUS = 3
MASK_THRESHOLD = 128
#: Folds of :func:`cv_fold` (cross-validation inside a set that has no test split of its own).
CV_FOLDS = 5


class DatasetError(ValueError):
    """A dataset folder or one of its files cannot be used; the message names it."""


@dataclass(frozen=True)
class Sample:
    """One image/mask pair.

    Attributes
    ----------
    stem : str
        File stem shared by the image and the mask.
    image_path, mask_path : str
        Absolute paths.
    label : str or None
        The ``class`` column of ``labels.csv`` for this stem, if there is one.
    split : {"dev", "test"}
        Which split the stem falls in (:func:`split_of`).
    """

    stem: str
    image_path: str
    mask_path: str
    label: str | None
    split: str

    def to_dict(self) -> dict:
        return {
            "stem": self.stem,
            "image_path": self.image_path,
            "mask_path": self.mask_path,
            "label": self.label,
            "split": self.split,
        }


@dataclass(frozen=True)
class DatasetProblem:
    """A file that was listed but skipped, and why.

    ``kind`` is one of ``no_mask``, ``no_image``, ``size_mismatch``, ``unreadable_image``,
    ``unreadable_mask``, ``duplicate_stem``, ``empty``, ``bad_labels``.
    """

    name: str
    kind: str
    detail: str

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "detail": self.detail}


@dataclass(frozen=True)
class FolderDataset:
    """The usable pairs of a dataset folder plus every problem found while listing it."""

    root: str
    name: str
    split: str
    samples: tuple[Sample, ...]
    problems: tuple[DatasetProblem, ...] = field(default_factory=tuple)

    def __len__(self) -> int:
        return len(self.samples)

    def problem_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for problem in self.problems:
            counts[problem.kind] = counts.get(problem.kind, 0) + 1
        return counts

    def to_dict(self) -> dict:
        return {
            "root": self.root,
            "name": self.name,
            "split": self.split,
            "n_samples": len(self.samples),
            "problem_counts": self.problem_counts(),
            "problems": [p.to_dict() for p in self.problems],
        }


def split_of(stem: str) -> str:
    """Return ``"test"`` or ``"dev"`` for a file stem.

    The first byte of SHA-1 of the UTF-8 stem, modulo :data:`TEST_MODULUS`, is 0 for the
    held-out test split. A hash (rather than a seeded shuffle) keeps the split of a stem
    fixed when files are added or removed.
    """
    digest = hashlib.sha1(stem.encode("utf-8")).digest()
    return "test" if digest[0] % TEST_MODULUS == 0 else "dev"


def cv_fold(stem: str, folds: int = CV_FOLDS) -> int:
    """Cross-validation fold (0 .. ``folds - 1``) of a file stem: third SHA-1 byte mod ``folds``.

    Used for sets evaluated by cross-validation rather than by :func:`split_of`
    (cracktile_real, docs/splits.md). The third byte is independent of the bytes that
    :func:`split_of` and the training tool's validation fold read.
    """
    return hashlib.sha1(stem.encode("utf-8")).digest()[2] % folds


def _list_by_stem(folder: Path, role: str, problems: list[DatasetProblem]) -> dict[str, Path]:
    found: dict[str, Path] = {}
    for path in sorted(folder.iterdir()):
        if not path.is_file() or path.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        if path.stem in found:
            problems.append(
                DatasetProblem(
                    f"{role}/{path.name}",
                    "duplicate_stem",
                    f"stem {path.stem!r} also has {found[path.stem].name}; using the first",
                )
            )
            continue
        found[path.stem] = path
    return found


def _header_size(path: Path) -> tuple[int, int]:
    """(height, width) from the file header, without decoding the pixels."""
    with Image.open(path) as im:
        width, height = im.size
    return height, width


def _read_labels(path: Path, problems: list[DatasetProblem]) -> dict[str, str]:
    if not path.is_file():
        return {}
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is None or not {"stem", "class"} <= set(reader.fieldnames):
                problems.append(
                    DatasetProblem(
                        path.name, "bad_labels", "labels.csv needs columns 'stem' and 'class'"
                    )
                )
                return {}
            return {row["stem"]: row["class"] for row in reader}
    except (UnicodeDecodeError, csv.Error) as exc:  # found by fuzzing: a non-UTF-8 file
        problems.append(DatasetProblem(path.name, "bad_labels", f"labels.csv is not UTF-8 CSV: {exc}"))
        return {}


def load_folder_dataset(root: str | Path, *, split: str = "all") -> FolderDataset:
    """List the image/mask pairs of a dataset folder.

    Parameters
    ----------
    root : str or Path
        Folder holding ``images/``, ``masks/`` and optionally ``labels.csv``.
    split : {"all", "dev", "test"}
        Keep every pair, or only the stems of one split (:func:`split_of`).

    Returns
    -------
    FolderDataset
        Usable pairs sorted by stem, and the problems found (unpaired files, size
        mismatches, unreadable headers). Problems are listed for the chosen split only.

    Raises
    ------
    DatasetError
        If ``root`` is not a folder or lacks ``images/`` or ``masks/``.
    """
    if split not in SPLITS:
        raise DatasetError(f"split must be one of {SPLITS}, got {split!r}")
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder")
    images_dir, masks_dir = root / "images", root / "masks"
    for sub in (images_dir, masks_dir):
        if not sub.is_dir():
            raise DatasetError(f"{root}: missing sub-folder {sub.name}/")

    problems: list[DatasetProblem] = []
    labels = _read_labels(root / "labels.csv", problems)
    images = _list_by_stem(images_dir, "images", problems)
    masks = _list_by_stem(masks_dir, "masks", problems)

    def wanted(stem: str) -> bool:
        return split == "all" or split_of(stem) == split

    samples: list[Sample] = []
    for stem in sorted(set(images) | set(masks)):
        if not wanted(stem):
            continue
        if stem not in masks:
            problems.append(DatasetProblem(f"images/{images[stem].name}", "no_mask",
                                           "no mask with this stem in masks/"))
            continue
        if stem not in images:
            problems.append(DatasetProblem(f"masks/{masks[stem].name}", "no_image",
                                           "no image with this stem in images/"))
            continue
        sizes = {}
        for role, path in (("image", images[stem]), ("mask", masks[stem])):
            try:
                sizes[role] = _header_size(path)
            except (OSError, UnidentifiedImageError) as exc:
                problems.append(DatasetProblem(f"{role}s/{path.name}", f"unreadable_{role}",
                                               f"cannot read the file header: {exc}"))
        if len(sizes) < 2:
            continue
        if sizes["image"] != sizes["mask"]:
            problems.append(
                DatasetProblem(
                    f"masks/{masks[stem].name}",
                    "size_mismatch",
                    f"mask is {sizes['mask'][0]}x{sizes['mask'][1]} (HxW), "
                    f"image is {sizes['image'][0]}x{sizes['image'][1]}",
                )
            )
            continue
        samples.append(
            Sample(stem, str(images[stem].resolve()), str(masks[stem].resolve()),
                   labels.get(stem), split_of(stem))
        )
    if not samples:
        problems.append(DatasetProblem(str(root), "empty", "no usable image/mask pairs"))
    return FolderDataset(str(root.resolve()), root.resolve().name, split, tuple(samples),
                         tuple(problems))


def read_image(path: str | Path) -> np.ndarray:
    """Decode an image file to ``(H, W, 3)`` uint8 BGR with :func:`eyehand.vision.io.load_image`.

    Raises
    ------
    DatasetError
        If the file is missing, truncated or cannot be decoded.
    """
    try:
        return load_image(path)
    except ImageError as exc:
        raise DatasetError(str(exc)) from None


def read_mask(path: str | Path) -> np.ndarray:
    """Decode a mask file to an ``(H, W)`` bool array (``True`` = defect).

    Anti-aliased or JPEG-compressed masks are thresholded at 128; colour masks are
    converted to gray first.

    Raises
    ------
    DatasetError
        If the file cannot be decoded.
    """
    try:
        return load_image(path, as_gray=True) >= MASK_THRESHOLD
    except ImageError as exc:
        raise DatasetError(str(exc)) from None


def read_sample(sample: Sample) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(image, mask)`` of a sample; raises :class:`DatasetError` on a bad file."""
    image = read_image(sample.image_path)
    mask = read_mask(sample.mask_path)
    if image.shape[:2] != mask.shape:
        raise DatasetError(
            f"{sample.mask_path}: mask is {mask.shape}, image is {image.shape[:2]}"
        )
    return image, mask

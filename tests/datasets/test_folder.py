"""Tests for eyehand.datasets.folder on small synthetic folders written to tmp_path."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from eyehand.datasets.folder import (
    DatasetError,
    load_folder_dataset,
    read_mask,
    read_sample,
    split_of,
)

SHARED = Path(__file__).resolve().parents[3] / "shared" / "datasets"


def _write(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), array)


def _pair(root: Path, stem: str, shape=(20, 30), mask_shape=None) -> None:
    image = np.full(shape, 128, np.uint8)
    mask = np.zeros(mask_shape or shape, np.uint8)
    mask[5:8, :] = 255
    _write(root / "images" / f"{stem}.png", image)
    _write(root / "masks" / f"{stem}.png", mask)


def test_pairs_by_stem_sorted_with_labels(tmp_path):
    for stem in ("b", "a", "c"):
        _pair(tmp_path, stem)
    (tmp_path / "labels.csv").write_text("stem,class\na,Crack\nb,Free\n")
    ds = load_folder_dataset(tmp_path)
    assert [s.stem for s in ds.samples] == ["a", "b", "c"]
    assert [s.label for s in ds.samples] == ["Crack", "Free", None]
    assert ds.problems == ()
    image, mask = read_sample(ds.samples[0])
    assert image.shape == (20, 30, 3) and image.dtype == np.uint8
    assert mask.dtype == bool and mask.sum() == 3 * 30


def test_every_bad_file_is_listed_by_name(tmp_path):
    _pair(tmp_path, "good")
    _write(tmp_path / "images" / "lonely.png", np.zeros((20, 30), np.uint8))
    _write(tmp_path / "masks" / "orphan.png", np.zeros((20, 30), np.uint8))
    _pair(tmp_path, "wrongsize", mask_shape=(10, 30))
    _pair(tmp_path, "badmask")
    (tmp_path / "masks" / "badmask.png").write_bytes(b"not a png at all")
    ds = load_folder_dataset(tmp_path)
    assert [s.stem for s in ds.samples] == ["good"]
    kinds = {p.name: p.kind for p in ds.problems}
    assert kinds == {
        "images/lonely.png": "no_mask",
        "masks/orphan.png": "no_image",
        "masks/wrongsize.png": "size_mismatch",
        "masks/badmask.png": "unreadable_mask",
    }
    assert ds.problem_counts()["no_mask"] == 1
    assert ds.to_dict()["n_samples"] == 1


def test_empty_folder_is_a_problem_not_a_crash(tmp_path):
    (tmp_path / "images").mkdir()
    (tmp_path / "masks").mkdir()
    ds = load_folder_dataset(tmp_path)
    assert len(ds) == 0
    assert [p.kind for p in ds.problems] == ["empty"]


def test_missing_subfolder_raises_naming_it(tmp_path):
    (tmp_path / "images").mkdir()
    with pytest.raises(DatasetError, match="masks/"):
        load_folder_dataset(tmp_path)
    with pytest.raises(DatasetError, match="not a folder"):
        load_folder_dataset(tmp_path / "nope")


def test_antialiased_mask_thresholded_at_128(tmp_path):
    mask = np.array([[0, 127, 128, 255]], np.uint8)
    _write(tmp_path / "m.png", mask)
    assert read_mask(tmp_path / "m.png").tolist() == [[False, False, True, True]]


def test_split_is_hash_of_stem_and_partitions(tmp_path):
    stems = [f"s{i:03d}" for i in range(60)]
    for stem in stems:
        _pair(tmp_path, stem, shape=(4, 4))
    dev = {s.stem for s in load_folder_dataset(tmp_path, split="dev").samples}
    test = {s.stem for s in load_folder_dataset(tmp_path, split="test").samples}
    assert dev | test == set(stems) and not dev & test
    # Hand rule: first SHA-1 byte divisible by 3 means test.
    expected = {s for s in stems if hashlib.sha1(s.encode()).digest()[0] % 3 == 0}
    assert test == expected
    assert all(split_of(s) == "test" for s in test)
    with pytest.raises(DatasetError, match="split"):
        load_folder_dataset(tmp_path, split="train")


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/datasets is absent")
def test_shared_magnetic_tile_loads_with_classes():
    ds = load_folder_dataset(SHARED / "magnetic_tile")
    # README of the shared sets: 670 pairs, 28 of class Crack, 476 Free.
    assert len(ds) == 670 and ds.problems == ()
    labels = [s.label for s in ds.samples]
    assert labels.count("Crack") == 28 and labels.count("Free") == 476

"""Fuzzing the folder-pairs dataset loader: random file names, contents and labels.csv.
It either lists the folder or raises DatasetError, every pair it returns is a real
image/mask pair of one size, and every stem it saw is either a sample or a problem.

CI runs a fixed, seeded subset (``FUZZ``); ``bench/fuzz.py`` runs the same check with
10 000+ examples (``TARGETS`` at the bottom).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import cv2
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from eyehand.datasets.folder import IMAGE_SUFFIXES, DatasetError, load_folder_dataset

FUZZ = settings(derandomize=True, max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def _png(h, w):
    return cv2.imencode(".png", np.zeros((h, w), np.uint8))[1].tobytes()


CONTENTS = {
    "png 8x6": _png(6, 8),
    "png 6x8": _png(8, 6),
    "png 8x6 again": _png(6, 8),
}
stems = st.text(alphabet="ab1 .-_#%&'é", min_size=1, max_size=6)
suffixes = st.sampled_from(IMAGE_SUFFIXES + (".PNG", ".txt", ""))
contents = st.one_of(st.sampled_from(sorted(CONTENTS)).map(CONTENTS.get), st.binary(max_size=64),
                     st.sampled_from(sorted(CONTENTS)).map(lambda k: CONTENTS[k][: len(CONTENTS[k]) // 2]))
files = st.lists(st.tuples(st.sampled_from(("images", "masks")), stems, suffixes, contents), max_size=10)
labels = st.one_of(st.none(), st.binary(max_size=80),
                   st.text(max_size=80).map(lambda t: ("stem,class\n" + t).encode("utf-8")))
layouts = st.tuples(files, labels, st.sampled_from(("all", "dev", "test")),
                    st.sets(st.sampled_from(("images", "masks")), max_size=2))


def check_folder(case) -> None:
    entries, labels_csv, split, missing_dirs = case
    root = Path(tempfile.mkdtemp(prefix="eyehand-fuzz-folder-"))
    try:
        for role in ("images", "masks"):
            (root / role).mkdir()
        written = {}
        for role, stem, suffix, data in entries:
            name = stem + suffix
            if name in (".", ".."):
                continue
            (root / role / name).write_bytes(data)
            written[f"{role}/{name}"] = (role, Path(name))
        if labels_csv is not None:
            (root / "labels.csv").write_bytes(labels_csv)
        for role in missing_dirs:
            shutil.rmtree(root / role)
        try:
            ds = load_folder_dataset(root, split=split)
        except DatasetError as exc:
            assert missing_dirs, f"refused a folder with images/ and masks/: {exc}"
            return
        assert not missing_dirs
        for s in ds.samples:
            with Image.open(s.image_path) as a, Image.open(s.mask_path) as b:
                assert a.size == b.size
            assert Path(s.image_path).stem == Path(s.mask_path).stem == s.stem
        # Nothing dropped silently: every listed stem of the split is a sample or named
        # by a problem (possibly through its partner file).
        named = {Path(p.name).stem for p in ds.problems}
        listed = {path.stem for role, path in written.values()
                  if path.suffix.lower() in IMAGE_SUFFIXES and path.stem}
        kept = {s.stem for s in ds.samples}
        for stem in listed:
            if split == "all" or _split(stem) == split:
                assert stem in kept or stem in named, (stem, ds.to_dict())
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _split(stem):
    from eyehand.datasets.folder import split_of

    return split_of(stem)


@FUZZ
@given(layouts)
def test_fuzz_folder_pairing(case):
    check_folder(case)


TARGETS = {"dataset folder pairing": (layouts, check_folder)}


def test_labels_that_are_not_utf8_are_a_problem_not_a_crash(tmp_path):
    # Found by the fuzzer: a labels.csv in Latin-1 raised UnicodeDecodeError.
    for role in ("images", "masks"):
        (tmp_path / role).mkdir()
        (tmp_path / role / "a.png").write_bytes(CONTENTS["png 8x6"])
    (tmp_path / "labels.csv").write_bytes("stem,class\na,fissur\xe9\n".encode("latin-1"))
    ds = load_folder_dataset(tmp_path)
    assert [s.stem for s in ds.samples] == ["a"] and ds.samples[0].label is None
    assert ds.problem_counts() == {"bad_labels": 1}

"""Morphology helpers against scikit-image / SciPy where the definitions coincide."""

import inspect

import numpy as np
import pytest
import scipy.ndimage as ndi
import skimage.morphology as skm
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from eyehand.vision import morphology as m


def _gray(seed=0, shape=(40, 50)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


@pytest.mark.parametrize("r", [0, 1, 2, 5])
def test_disk_matches_skimage(r):
    np.testing.assert_array_equal(m.disk(r), skm.disk(r))


@pytest.mark.parametrize(
    "ours, theirs",
    [
        (m.erosion, skm.erosion),
        (m.dilation, skm.dilation),
        (m.opening, skm.opening),
        (m.closing, skm.closing),
        (m.white_tophat, skm.white_tophat),
        (m.black_tophat, skm.black_tophat),
    ],
)
@pytest.mark.parametrize("r", [1, 3])
def test_gray_morphology_matches_skimage(ours, theirs, r):
    # skimage's mode="ignore" is OpenCV's default border: outside pixels never win.
    img = _gray()
    expected = theirs(img, skm.disk(r), mode="ignore")
    out = ours(img, r)
    assert out.dtype == np.uint8 and out.shape == img.shape
    np.testing.assert_array_equal(out, expected)


def test_bool_in_bool_out_and_square_footprint():
    mask = _gray(1) > 128
    out = m.opening(mask, np.ones((3, 3)))
    assert out.dtype == np.bool_
    np.testing.assert_array_equal(out, skm.opening(mask, np.ones((3, 3), bool), mode="ignore"))


def test_tophats_pick_out_small_details():
    img = np.full((30, 30), 100, np.uint8)
    img[10, 5:25] = 200  # a thin bright line
    img[20, 5:25] = 20  # a thin dark line
    white = m.white_tophat(img, 2)
    black = m.black_tophat(img, 2)
    assert white[10, 15] == 100 and white[20, 15] == 0 and white[0, 0] == 0
    assert black[20, 15] == 80 and black[10, 15] == 0


@settings(max_examples=40, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 20), st.integers(1, 20))), st.integers(1, 8))
def test_remove_small_objects_matches_skimage(mask, min_size):
    # Our min_size keeps components of >= min_size pixels, as skimage's min_size did;
    # skimage >= 0.26 spells it max_size = min_size - 1 (removes those of <= max_size).
    # 8-connectivity is skimage's connectivity=2.
    size = {"max_size": min_size - 1} if "max_size" in inspect.signature(skm.remove_small_objects).parameters else {"min_size": min_size}
    expected = skm.remove_small_objects(mask, connectivity=2, **size)
    np.testing.assert_array_equal(m.remove_small_objects(mask, min_size), expected)
    expected4 = skm.remove_small_objects(mask, connectivity=1, **size)
    np.testing.assert_array_equal(m.remove_small_objects(mask, min_size, connectivity=4), expected4)


@settings(max_examples=40, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 20), st.integers(1, 20))))
def test_fill_holes_matches_scipy(mask):
    np.testing.assert_array_equal(m.fill_holes(mask), ndi.binary_fill_holes(mask))


def test_uint8_masks_come_back_as_0_255():
    mask = np.zeros((9, 9), np.uint8)
    mask[2:7, 2:7] = 1
    mask[4, 4] = 0
    filled = m.fill_holes(mask)
    assert filled.dtype == np.uint8 and set(np.unique(filled)) == {0, 255} and filled[4, 4] == 255
    assert m.remove_small_objects(mask, 30).max() == 0


def test_skeleton_of_a_bar_is_its_midline():
    mask = np.zeros((21, 60), bool)
    mask[8:13, 5:55] = True  # 5 px thick bar, rows 8..12
    skel = m.skeletonize(mask)
    np.testing.assert_array_equal(skel, skm.skeletonize(mask))
    assert skel.dtype == np.bool_
    # Away from the ends (where thinning leaves short diagonal tails), one pixel per column
    # on the middle row 10.
    middle = skel[:, 10:50]
    assert (middle.sum(axis=0) == 1).all() and set(np.nonzero(middle)[0]) == {10}


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda: m.disk(-1), ValueError, "radius"),
        (lambda: m.disk(1.5), ValueError, "radius"),
        (lambda: m.opening(np.zeros((5, 5), np.uint8), np.ones((2, 2))), ValueError, "odd"),
        (lambda: m.opening(np.zeros((5, 5), np.uint8), np.array([[1, 1, 0]])), ValueError, "symmetric"),
        (lambda: m.opening(np.zeros((5, 5), np.int64), 1), TypeError, "image must have dtype"),
        (lambda: m.fill_holes(np.zeros((5, 5, 3), np.uint8)), ValueError, "mask"),
        (lambda: m.remove_small_objects(np.zeros((5, 5), bool), 3, connectivity=6), ValueError, "connectivity"),
    ],
)
def test_bad_input(call, exc, words):
    with pytest.raises(exc, match=words):
        call()

"""Colour masks and blobs: drawn discs with known centre and radius, a property test of
areas against SciPy's labelling, hue wrap-around, filters, ROI and bad input."""

import dataclasses
import json
import math

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from eyehand.vision.blobs import color_blobs, find_blobs, hsv_mask

ORANGE_BGR = (0, 128, 255)  # hue 15 (30 deg / 2) in OpenCV units
BLUE_BGR = (255, 64, 0)  # hue ~ 112


def _scene():
    img = np.full((240, 320, 3), (90, 110, 100), np.uint8)  # dull green-grey, low saturation
    cv2.circle(img, (100, 120), 25, ORANGE_BGR, -1)
    cv2.circle(img, (250, 60), 12, BLUE_BGR, -1)
    return img


def test_disc_centre_radius_bbox():
    mask = np.zeros((120, 160), np.uint8)
    cv2.circle(mask, (70, 50), 20, 255, -1)
    (blob,) = find_blobs(mask)
    # The digital disc is symmetric about its centre pixel: the centroid is exact.
    assert blob.centre == pytest.approx((70.0, 50.0), abs=1e-9)
    assert blob.area == np.count_nonzero(mask)
    assert blob.radius == pytest.approx(math.sqrt(np.count_nonzero(mask) / math.pi))
    assert abs(blob.radius - 20) <= 0.5  # pixel count ~ pi r^2 to within the rim's quantisation
    assert abs(blob.enclosing_radius - 20) <= 1.0  # contour pixel centres lie within r
    assert blob.bbox == (50, 30, 41, 41)
    assert 0.8 < blob.circularity <= 1.0


def test_circularity_of_square_and_line():
    mask = np.zeros((60, 60), np.uint8)
    mask[10:30, 10:30] = 1  # contour polygon is a 19 x 19 square: 4 pi 19^2 / 76^2 = pi/4
    mask[45, 5:55] = 1
    square, line = find_blobs(mask)
    assert square.circularity == pytest.approx(math.pi / 4, rel=1e-9)
    assert square.area == 400 and line.area == 50
    assert line.circularity == 0.0
    assert [b.area for b in find_blobs(mask, min_circularity=0.5)] == [400]


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 24), st.integers(1, 24))))
def test_areas_match_scipy_filled_components(mask):
    # Expected: fill holes (background 4-connected, as the outer contour sees them), then
    # label 8-connected components and count their pixels.
    filled = ndi.binary_fill_holes(mask)
    labels, n = ndi.label(filled, structure=np.ones((3, 3)))
    expected = sorted(np.bincount(labels.ravel())[1:].tolist(), reverse=True)
    blobs = find_blobs(mask)
    assert [b.area for b in blobs] == expected
    assert len(blobs) == n


def test_hole_is_filled_and_island_inside_is_part_of_it():
    mask = np.zeros((40, 40), np.uint8)
    mask[5:35, 5:35] = 1
    mask[10:30, 10:30] = 0
    mask[18:22, 18:22] = 1  # island in the hole
    assert [b.area for b in find_blobs(mask)] == [900]


def test_area_filters_and_sorting():
    mask = np.zeros((50, 80), np.uint8)
    mask[5:10, 5:10] = 1  # 25
    mask[20:30, 20:30] = 1  # 100
    mask[40:42, 60:62] = 1  # 4
    assert [b.area for b in find_blobs(mask)] == [100, 25, 4]
    assert [b.area for b in find_blobs(mask, min_area=5, max_area=50)] == [25]


def test_hsv_mask_matches_numpy_threshold_with_wrap():
    # Every hue at full saturation and value, plus a low-saturation row.
    hsv = np.zeros((2, 180, 3), np.uint8)
    hsv[:, :, 0] = np.arange(180)
    hsv[0, :, 1:] = 255
    hsv[1, :, 1], hsv[1, :, 2] = 40, 255
    bgr = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    h, s, v = np.moveaxis(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV).astype(int), 2, 0)
    sv = (s >= 100) & (v >= 50)
    wrapped = hsv_mask(bgr, (170, 100, 50), (10, 255, 255))
    np.testing.assert_array_equal(wrapped > 0, ((h >= 170) | (h <= 10)) & sv)
    plain = hsv_mask(bgr, (10, 100, 50), (30, 255, 255))
    np.testing.assert_array_equal(plain > 0, (h >= 10) & (h <= 30) & sv)
    assert wrapped.dtype == np.uint8 and set(np.unique(wrapped)) <= {0, 255}
    assert wrapped[0].any() and not wrapped[1].any()


def test_color_blobs_finds_each_ball():
    img = _scene()
    (orange,) = color_blobs(img, (5, 150, 150), (25, 255, 255))
    assert orange.centre == pytest.approx((100, 120), abs=1e-6)
    assert abs(orange.radius - 25) <= 0.5
    (blue,) = color_blobs(img, (100, 150, 150), (125, 255, 255))
    assert blue.centre == pytest.approx((250, 60), abs=1e-6)
    assert color_blobs(img, (5, 150, 150), (25, 255, 255), max_radius=20) == []
    assert color_blobs(img, (0, 150, 150), (179, 255, 255), min_radius=20) == [orange]


def test_precomputed_hsv_gives_same_mask():
    img = _scene()
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    np.testing.assert_array_equal(hsv_mask(img, (5, 150, 150), (25, 255, 255), hsv=hsv),
                                  hsv_mask(img, (5, 150, 150), (25, 255, 255)))


def test_roi_search_reports_full_image_coordinates():
    img = _scene()
    full = color_blobs(img, (100, 150, 150), (125, 255, 255))
    in_roi = color_blobs(img, (100, 150, 150), (125, 255, 255), roi=(220, 30, 60, 60))
    assert in_roi == full
    assert color_blobs(img, (100, 150, 150), (125, 255, 255), roi=(0, 0, 100, 100)) == []
    assert color_blobs(img, (100, 150, 150), (125, 255, 255), roi=(1000, 1000, 5, 5)) == []
    # A ROI hanging over the border is clipped.
    assert color_blobs(img, (100, 150, 150), (125, 255, 255), roi=(200, -50, 500, 200)) == full


def test_blob_is_frozen_and_serialisable():
    mask = np.zeros((20, 20), np.uint8)
    mask[4:9, 6:12] = 1
    (blob,) = find_blobs(mask.astype(bool))
    d = json.loads(json.dumps(blob.to_dict()))
    assert d["bbox"] == [6, 4, 6, 5] and d["area"] == 30 and d["centre"] == [8.5, 6.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        blob.area = 3


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda: hsv_mask(np.zeros((4, 4), np.uint8), (0, 0, 0), (9, 9, 9)), ValueError, "bgr"),
        (lambda: hsv_mask(np.zeros((4, 4, 3), np.float32), (0, 0, 0), (9, 9, 9)), TypeError, "bgr"),
        (lambda: hsv_mask(np.zeros((4, 4, 3), np.uint8), (0, 0), (9, 9, 9)), ValueError, "lower"),
        (lambda: hsv_mask(np.zeros((4, 4, 3), np.uint8), (0, 0, 0), (200, 9, 9)), ValueError, "upper"),
        (lambda: hsv_mask(np.zeros((4, 4, 3), np.uint8), (0, 90, 0), (9, 9, 9)), ValueError, "saturation"),
        (lambda: find_blobs(np.zeros((4, 4, 3), np.uint8)), ValueError, "mask"),
        (lambda: color_blobs(np.zeros((4, 4, 3), np.uint8), (0, 0, 0), (9, 9, 9), roi=(0, 0)), ValueError, "roi"),
    ],
)
def test_bad_input(call, exc, words):
    with pytest.raises(exc, match=words):
        call()

import numpy as np

from eyehand.servo.visibility import check_visibility


def test_visible_inside_and_in_front():
    assert check_visibility([[0.0, 0.0], [639.0, 479.0]], [1.0, 2.0], 640, 480).ok


def test_out_of_image_names_the_points():
    v = check_visibility([[10.0, 10.0], [700.0, 10.0]], 1.0, 640, 480)
    assert not v.ok and "[1]" in v.reason and "640x480" in v.reason


def test_behind_camera_comes_first():
    v = check_visibility([[10.0, 10.0], [np.nan, np.nan]], [1.0, -0.5], 640, 480)
    assert not v.ok and "behind" in v.reason and "[1]" in v.reason


def test_margin():
    assert not check_visibility([[5.0, 100.0]], 1.0, 640, 480, margin=10).ok

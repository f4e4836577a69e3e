import numpy as np
import pytest

from eyehand.servo.pose import square_corners, tile_pose_from_corners
from eyehand.servo.se3 import pose_from_translation_theta_u
from eyehand.vision.camera import PinholeCamera

CAM = PinholeCamera.from_fov(640, 480, 60.0)


@pytest.mark.parametrize("method", ["ippe_square", "ippe"])
def test_pose_from_exact_corners(method):
    rng = np.random.default_rng(7)
    for _ in range(20):
        c_T_o = pose_from_translation_theta_u(
            [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.2, 0.6)],
            rng.uniform(-0.6, 0.6, 3),
        )
        uv = CAM.project(square_corners(0.1) @ c_T_o[:3, :3].T + c_T_o[:3, 3])
        np.testing.assert_allclose(tile_pose_from_corners(CAM, uv, 0.1, method), c_T_o, atol=1e-8)


def test_upright_fronto_parallel_tile_has_identity_rotation():
    uv = CAM.project(square_corners(0.1) + [0, 0, 0.3])
    # TL is up-left in the image: smaller u and v than BR
    assert uv[0, 0] < uv[2, 0] and uv[0, 1] < uv[2, 1]
    np.testing.assert_allclose(tile_pose_from_corners(CAM, uv, 0.1)[:3, :3], np.eye(3), atol=1e-9)


def test_bad_input():
    with pytest.raises(ValueError, match="uv"):
        tile_pose_from_corners(CAM, np.zeros((3, 2)), 0.1)
    with pytest.raises(ValueError, match="side"):
        tile_pose_from_corners(CAM, np.zeros((4, 2)), 0.0)


def test_exactly_fronto_parallel_view_that_makes_ippe_return_nan():
    # Found in a PBVS run: OpenCV's IPPE and IPPE_SQUARE both return NaN for these corners.
    c_T_o = np.eye(4)
    c_T_o[:3, 3] = [0.03531, 0.0, 0.3]
    uv = CAM.project(square_corners(0.1) + c_T_o[:3, 3])
    np.testing.assert_allclose(tile_pose_from_corners(CAM, uv, 0.1), c_T_o, atol=1e-9)

import numpy as np
import pytest

from eyehand.loops.wall import TOOL_T_CAMERA, TiledWall, wrist_camera
from eyehand.servo.pose import square_corners
from eyehand.servo.se3 import inv_pose
from eyehand.vision.corners import detect_quad_corners

WALL = TiledWall()


def test_frames_are_rotations_and_the_centre_tile_is_straight_ahead():
    for T in (WALL.base_T_w, WALL.base_T_tile(2, 7), WALL.pregrasp_tool_pose(4, 5)):
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-15)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(WALL.base_T_tile(4, 5)[:3, 3], [0.42, 0.0, 0.25], atol=1e-12)
    # neighbours one pitch (tile + grout = 54 mm) apart, to the arm's right is base −y
    np.testing.assert_allclose(WALL.base_T_tile(4, 6)[:3, 3], [0.42, -0.054, 0.25], atol=1e-12)
    pre = WALL.pregrasp_tool_pose(4, 5, standoff=0.08)
    np.testing.assert_allclose(pre[:3, 2], [1, 0, 0], atol=1e-15)  # approach into the wall
    np.testing.assert_allclose(pre[:3, 3], [0.34, 0.0, 0.25], atol=1e-12)
    with pytest.raises(ValueError, match="outside"):
        WALL.tile_centre_w(9, 0)


def test_rendered_tile_corners_match_the_wall_geometry():
    # The texture layout and the tile geometry must agree to a fraction of a pixel,
    # or the loop's taught goal would not be the pre-grasp pose.
    cam = wrist_camera()
    base_T_c = WALL.pregrasp_tool_pose(4, 5) @ TOOL_T_CAMERA
    c_T_tile = inv_pose(base_T_c) @ WALL.base_T_tile(4, 5)
    truth = cam.project(square_corners(WALL.side) @ c_T_tile[:3, :3].T + c_T_tile[:3, 3])
    uv = detect_quad_corners(WALL.render(cam, base_T_c), polarity="bright", near=truth.mean(axis=0))
    np.testing.assert_allclose(uv, truth, atol=0.05)

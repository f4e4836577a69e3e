import numpy as np
import pytest

from eyehand.robot.backends.pybullet import PyBulletArm
from eyehand.robot.backends.pybullet_scene import TileWall, TileWallSpec, Tray, TraySpec
from eyehand.robot.pick_place import pick_and_place, reachable_tiles


def test_wall_tiles_are_separate_bodies_held_until_released():
    spec = TileWallSpec(rows=2, cols=3)
    with PyBulletArm() as arm:
        wall = TileWall(arm.client, spec)
        assert len(set(wall.bodies.values())) == 6
        start = wall.tile_position((1, 1))
        np.testing.assert_allclose(start, spec.tile_center(1, 1), atol=1e-9)
        wall.release((1, 1))
        arm.wait(0.3)
        # a free tile drops the width of the grout gap onto the tile below, no further
        dropped = wall.tile_position((1, 1))
        assert dropped[2] == pytest.approx(start[2] - spec.gap, abs=2e-3)
        np.testing.assert_allclose(wall.tile_position((0, 1)), spec.tile_center(0, 1), atol=1e-4)
        wall.remove((0, 0))
        assert (0, 0) not in wall.bodies


def test_tray_contains():
    with PyBulletArm() as arm:
        tray = Tray(arm.client, TraySpec(center=(0.2, 0.1)))
        assert tray.contains(np.array([0.2, 0.1, 0.01]))
        assert not tray.contains(np.array([0.3, 0.1, 0.01]))
        assert not tray.contains(np.array([0.2, 0.1, 0.2]))


def test_pick_a_tile_from_the_wall_and_place_it_on_the_tray():
    spec = TileWallSpec(center_y=0.05)
    keys = reachable_tiles(spec)
    assert (1, 2) in keys
    res = pick_and_place(spec, (1, 2))
    assert res.held_through_move, res.reason
    assert res.success, res.reason
    # dropped from 4 cm above the floor: the drop target is the tray centre
    assert res.placement_error_mm < 10.0

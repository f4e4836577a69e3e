"""Pick a tile out of the wall and place it on the tray, in PyBullet.

The arm stands on its rail (the thesis's "mobile base"), because a yaw–pitch–pitch–pitch–
roll arm can point its tool perpendicular to the wall only straight in front of its base:
the rail brings the base in front of the tile's column, the tool approaches horizontally
along +x with the jaws closing vertically (onto the tile's top and bottom edges, through
the grout gaps), the tile's mortar is cut once the jaws hold it, and the arm retracts,
rides to the tray and lets go from above with the tool pointing down.

Success means the tile came to rest inside the tray; the placement error is the
horizontal distance from its centre to the tray's centre (the drop target).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyehand.robot import ik_analytic
from eyehand.robot import model as arm
from eyehand.robot.backends.pybullet import PyBulletArm
from eyehand.robot.backends.pybullet_scene import TileWall, TileWallSpec, Tray, TraySpec
from eyehand.robot.trajectories import cartesian_line, quintic

HOME = np.array([0.0, -0.2, 1.2, 0.6, 0.0])


@dataclass(frozen=True)
class PickPlaceResult:
    """One pick-and-place trial."""

    success: bool
    placement_error_mm: float
    tile: tuple[int, int]
    tile_final_m: tuple[float, float, float]
    held_through_move: bool
    reason: str

    def to_dict(self) -> dict:
        return {"success": self.success, "placement_error_mm": self.placement_error_mm,
                "tile": list(self.tile), "tile_final_m": list(self.tile_final_m),
                "held_through_move": self.held_through_move, "reason": self.reason}


def _samples(duration: float, dt: float) -> np.ndarray:
    return np.arange(1, int(round(duration / dt)) + 1) * dt


def grasp_pose_in_base(wall: TileWallSpec, center: np.ndarray, rail_y: float,
                       clearance: float = 0.0005, back_off: float = 0.0) -> np.ndarray:
    """``base_T_tool`` that puts the fixed jaw ``clearance`` above the tile's top edge,
    the tool point at the tile's mid-thickness, approach +x, jaws closing along −z."""
    half_gap = arm.GRIPPER_GEOMETRY["half_gap"]
    tool_z = center[2] + wall.tile_size / 2 + clearance - half_gap
    p = np.array([center[0] - back_off, center[1] - rail_y, tool_z])
    return ik_analytic.pose_from_task(p, 0.0, 0.0)


def drop_pose_in_base(offset_x: float) -> np.ndarray:
    """Tool pointing down 5 cm above the table, 0.17 m in front of the base."""
    return ik_analytic.pose_from_task([0.17 - offset_x, 0.0, 0.05], np.pi / 2, 0.0)


def reachable_tiles(wall: TileWallSpec, back_off: float = 0.04) -> list[tuple[int, int]]:
    """Tiles whose grasp and pre-grasp poses have IK solutions (rail under each column)."""
    keys = []
    for r in range(wall.rows):
        for c in range(wall.cols):
            center = wall.tile_center(r, c)
            ok = all(ik_analytic.solve(*ik_analytic.task_from_pose(
                grasp_pose_in_base(wall, center, center[1], back_off=b))).ok for b in (0.0, back_off))
            if ok:
                keys.append((r, c))
    return keys


def pick_and_place(wall_spec: TileWallSpec, tile: tuple[int, int], tray_spec: TraySpec = TraySpec(),
                   time_step: float = 1 / 500, back_off: float = 0.04, gui: bool = False,
                   settle: float = 1.0) -> PickPlaceResult:
    """Run one trial in a fresh scene; see the module docstring."""
    dt = time_step
    with PyBulletArm(rail=True, gui=gui, time_step=dt, q0=HOME) as robot:
        wall = TileWall(robot.client, wall_spec)
        tray = Tray(robot.client, tray_spec)
        center = wall_spec.tile_center(*tile)
        rail_y = float(center[1])
        robot.set_gripper(0.0)
        pre = grasp_pose_in_base(wall_spec, center, rail_y, back_off=back_off)
        grasp = grasp_pose_in_base(wall_spec, center, rail_y)
        q_pre = ik_analytic.solve(*ik_analytic.task_from_pose(pre)).closest_to(HOME)
        # 1. ride the rail in front of the column while the arm swings to the pre-grasp
        t = _samples(2.0, dt)
        q_path = quintic(HOME, q_pre, 2.0, t)[0]
        rail_path = quintic(0.0, rail_y, 2.0, t)[0][:, 0]
        robot.follow(q_path, rail_path)
        robot.wait(0.3)
        # 2. straight in along +x: the jaws slide into the grout gaps
        t = _samples(1.0, dt)
        robot.follow(ik_analytic.solve_path(cartesian_line(pre, grasp, 1.0, t), q_pre))
        robot.wait(0.3)
        # 3. close, then cut the mortar
        robot.close_gripper()
        robot.wait(0.5)
        wall.release(tile)
        robot.wait(0.2)
        # 4. straight out, then ride to the tray with the tool turning down
        t = _samples(1.0, dt)
        q_now = robot.read_joints()
        out = grasp.copy()
        out[0, 3] -= back_off
        q_out_path = ik_analytic.solve_path(cartesian_line(grasp, out, 1.0, t), q_now)
        robot.follow(q_out_path)
        held_out = _held(robot, wall, tile)
        # the tile hangs 2.5 mm off the tool point along tool -x (see grasp_pose_in_base)
        offset = wall_spec.tile_size / 2 + 0.0005 - arm.GRIPPER_GEOMETRY["half_gap"]
        drop = drop_pose_in_base(-offset)
        q_drop = ik_analytic.solve(*ik_analytic.task_from_pose(drop)).closest_to(q_out_path[-1])
        t = _samples(2.5, dt)
        robot.follow(quintic(q_out_path[-1], q_drop, 2.5, t)[0],
                     quintic(rail_y, tray_spec.center[1], 2.5, t)[0][:, 0])
        robot.wait(0.3)
        held_move = held_out and _held(robot, wall, tile)
        # 5. let go
        robot.open_gripper()
        robot.wait(settle)
        final = wall.tile_position(tile)
    err = float(np.hypot(final[0] - tray_spec.center[0], final[1] - tray_spec.center[1]) * 1e3)
    inside = tray.contains(final)
    reason = "placed" if inside else ("dropped before the tray" if not held_move else "missed the tray")
    return PickPlaceResult(inside, err, tuple(tile), tuple(float(x) for x in final), held_move, reason)


def _held(robot: PyBulletArm, wall: TileWall, tile) -> bool:
    """The tile is between the jaws: within 2 cm of the tool point."""
    return bool(np.linalg.norm(wall.tile_position(tile) - robot.tool_pose()[:3, 3]) < 0.02)


def random_trials(n: int = 20, seed: int = 0, **kwargs) -> list[PickPlaceResult]:
    """``n`` trials with the wall shifted at random (x ±1 cm, y ±10 cm, z ±2 cm) and a random
    reachable tile each time."""
    rng = np.random.default_rng(seed)
    results = []
    for _ in range(n):
        spec = TileWallSpec(face_x=0.40 + rng.uniform(-0.01, 0.01),
                            center_y=rng.uniform(-0.1, 0.1),
                            bottom_z=0.06 + rng.uniform(-0.02, 0.02))
        keys = reachable_tiles(spec)
        tile = keys[rng.integers(len(keys))]
        results.append(pick_and_place(spec, tile, **kwargs))
    return results

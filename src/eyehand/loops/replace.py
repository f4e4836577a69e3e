"""The replacement mission: survey → for each tile to replace: remove → set → verify.

:func:`run_mission` photographs the wall with the fixed overview camera, lets
``inspect_image`` decide, and for every tile it marks ``replace``: servos the wrist camera
to it (PBVS on its corners), grips it, pulls with the force watched until the bond breaks
(one retry with a higher force limit), drops it in the bin, takes a new tile from the
magazine the same way, aligns it with the hole on the overview photo of itself and the
neighbours' lattice, presses it in and lets go. A last photo is inspected again: the new
tile must be found in the lattice and crack-free, and its seat is measured against the
neighbours from that photo and, for scoring only, from the simulation's truth.
"""

from __future__ import annotations

import time

import numpy as np

from eyehand.loops import replace_motion as mo
from eyehand.loops.replace_report import MissionReport, TileReport, truth_seat
from eyehand.loops.replace_scene import SET_FORCE, MissionSpec
from eyehand.loops.replace_survey import seat_in_lattice, survey
from eyehand.loops.replace_world import Realism, ReplaceWorld
from eyehand.servo.pose import tile_pose_from_corners
from eyehand.servo.se3 import inv_pose
from eyehand.vision.corners import detect_quad_corners

FORCE_LIMIT = 15.0  # N, first pull; the retry allows RETRY_FACTOR times more
RETRY_FACTOR = 1.6
PRE_SET = 0.005  # the new tile waits this far out of its seat while it is aligned (m)
SEAT_TOL = 0.0003  # alignment and re-seat threshold (m)


class _Steps:
    def __init__(self, world):
        self.world, self.logs = world, []

    def __call__(self, name, fn, *a, **kw):
        log = mo.StepLog(name, self.world.t)
        self.logs.append(log)
        try:
            out = fn(*a, **kw)
        except mo.MissionStop as exc:
            log.ok, log.note = False, str(exc)
            raise
        finally:
            log.end = self.world.t
        return out


def lattice_pose(tiles, cell, pitch) -> np.ndarray:
    """``world_T_tile`` of lattice cell ``cell`` = (row, col) from the located neighbours."""
    others = [t for t in tiles if (t.row, t.col) != tuple(cell)]
    R = np.mean([t.world_T_tile[:3, :3] for t in others], axis=0)
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    origins = [t.world_T_tile[:3, 3] - R @ [t.col * pitch, t.row * pitch, 0.0] for t in others]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.mean(origins, axis=0) + R @ [cell[1] * pitch, cell[0] * pitch, 0.0]
    return T


def _remove(world, steps, tile, body_of, report):
    """PBVS, grasp, pull (retry once stronger), bin. Returns the pulled body or None."""
    estimate, it = steps("pbvs approach", mo.pbvs_to_tile, world, tile.world_T_tile @ _pre(world))
    report.pbvs_iterations = it
    limit = FORCE_LIMIT
    for attempt in (1, 2):
        if not steps("grasp", mo.grasp, world, estimate):
            report.notes.append("grasp closed on nothing")
            steps("release", mo.release_and_back_off, world)
            return None
        body = body_of(world)
        result = steps("pull", mo.pull, world, body, estimate, limit)
        report.peak_pull_n = max(report.peak_pull_n or 0.0, result.peak_force) if world.physics else None
        if result.came_out:
            report.pull_attempts = attempt
            steps("carry to bin", mo.carry_to_bin, world)
            return body
        report.notes.append(f"pull {attempt}: {result.reason}")
        steps("release", mo.release_and_back_off, world, 0.0 if attempt == 1 else 0.04)
        if attempt == 1:
            mo.move_to_pose(world, estimate @ mo.tile_T_tool(world, mo.BACK_OFF), 0.5, straight=True)
        limit *= RETRY_FACTOR
    report.pull_attempts = 2
    return None


def _pre(world):
    """Tile frame to pre-grasp: an identity; the estimate stays the tile's pose."""
    return np.eye(4)


def _held_body(world):
    """The body between the jaws (simulation bookkeeping for the load cell, never a decision)."""
    tool = world.tool_pose(*world._true_joints())
    return min(world.scene.faces, key=lambda b: np.linalg.norm(world.scene.pose(b)[:3, 3] - tool[:3, 3]))


def _align(world, hole, held_tool_T_tile, max_iter: int = 6):
    """Eye-to-hand: move the held tile until the overview photo puts it on the hole."""
    side = world.spec.wall.tile_size
    target = hole.copy()
    target[:3, 3] -= hole[:3, 2] * PRE_SET
    tool_goal = target @ inv_pose(held_tool_T_tile)
    mo.move_to_pose(world, tool_goal, 1.0)
    err = np.inf
    for k in range(max_iter):
        world.wait(0.15)
        tool = world.tool_pose()
        guess = tool @ held_tool_T_tile
        near = mo.predicted_corners(world.overview, world.world_T_overview, guess, side).mean(axis=0)
        photo = world.photo_overview()
        uv = detect_quad_corners(photo, polarity="bright", near=near)
        if uv is None or np.linalg.norm(uv.mean(axis=0) - near) > 0.5 * np.ptp(uv[:, 0]):
            # the gripper hides the held tile: it stays where the hole's lattice estimate and
            # the grasp put it (open loop on the tile, closed on the hole)
            return None, k
        held = world.world_T_overview @ tile_pose_from_corners(world.overview, uv, side, refine=1)
        d = inv_pose(target) @ held
        err = float(np.hypot(d[0, 3], d[1, 3]))
        if err < SEAT_TOL and k > 0:
            return err, k
        fix = np.eye(4)
        fix[:2, 3] = -d[:2, 3]
        ang = np.arctan2(d[1, 0], d[0, 0])
        c, s = np.cos(-ang), np.sin(-ang)
        fix[:2, :2] = [[c, -s], [s, c]]
        # move the tile by the correction, expressed in the hole's frame
        tool_goal = target @ fix @ inv_pose(target) @ tool_goal
        mo.move_to_pose(world, tool_goal, 0.4)
    return err, max_iter


def _press(world, body, hole):
    into = hole[:3, 2]
    state = {"peak": 0.0}

    def watch():
        f = world.wrist_force(into)
        state["peak"] = max(state["peak"], f)
        return f > SET_FORCE

    world.tare_force()
    goal = world.tool_pose(world.q_cmd, world.rail_cmd)
    goal[:3, 3] += into * (PRE_SET + (0.002 if world.physics else 0.0))
    mo.move_to_pose(world, goal, 0.8, straight=True, watch=watch)
    world.scene.set_in_place(body)
    return state["peak"]


def _set(world, steps, hole, report, slot):
    """Take magazine tile ``slot``, align it on the hole, press, release. Returns its body."""
    scene = world.scene
    guess = np.eye(4)
    guess[:3, :3] = hole[:3, :3]
    guess[:3, 3] = scene.magazine_slot(slot) - [world.spec.wall.thickness / 2, 0, 0]  # the fixture's place
    estimate, _ = steps("pbvs to magazine", mo.pbvs_to_tile, world, guess)
    if not steps("grasp new", mo.grasp, world, estimate):
        raise mo.MissionStop("could not grip the new tile in the magazine")
    body = _held_body(world)
    got = steps("take from magazine", mo.pull, world, body, estimate, FORCE_LIMIT)
    if not got.came_out:
        raise mo.MissionStop(f"could not take the new tile: {got.reason}")
    held_tool_T_tile = mo.tile_T_tool(world, 0.0)
    held_tool_T_tile = inv_pose(held_tool_T_tile)
    err, it = steps("align in hole", _align, world, hole, held_tool_T_tile)
    if err is None:
        report.notes.append("held tile hidden from the overview camera: placed on the lattice estimate")
    report.align_error_mm = None if err is None else round(err * 1e3, 3)
    report.press_force_n = steps("press", _press, world, body, hole) if world.physics else None
    steps("release", mo.release_and_back_off, world)
    return body


def run_mission(spec: MissionSpec, backend: str = "pybullet", realism: Realism = Realism(), mirror=None,
                on_frame=None, progress=None, inject: tuple = ()) -> MissionReport:
    """Run the whole mission on one wall; see the module docstring. ``inject`` names faults
    to provoke: ``"slip"`` (the jaws grip with no force), ``"lost"`` (the wrist camera goes
    dark while servoing), ``"bad_seat"`` (the new tile is knocked out of place once)."""
    wall_clock = time.perf_counter()
    world = ReplaceWorld(spec, backend=backend, realism=realism, mirror=mirror, seed=spec.seed, on_frame=on_frame)
    report = MissionReport(spec=spec, backend=backend, realism=realism)
    try:
        _mission(world, report, progress or (lambda msg: None), inject)
    except KeyboardInterrupt:
        report.stop_reason = "interrupted (Ctrl-C): arm sent to its safe pose"
        try:
            mo.go_home(world, 1.0)
        except KeyboardInterrupt:
            pass
    except mo.MissionStop as exc:
        report.stop_reason = f"safe stop: {exc}"
        world.command(world.read_joints()[0], world.rail_cmd)
    finally:
        report.sim_time_s = world.t
        report.wall_clock_s = time.perf_counter() - wall_clock
        world.close()
    return report


def _mission(world, report, progress, inject):
    w = world.spec.wall
    steps = _Steps(world)
    before = survey(world.photo_overview(), world.overview, world.world_T_overview, w.tile_size)
    report.before = before
    if not before.ok:
        raise mo.MissionStop(f"survey: {before.inspection.error}")
    for k, tile in enumerate(before.to_replace):
        progress(f"tile {k + 1}/{len(before.to_replace)}: lattice ({tile.row}, {tile.col})")
        t0 = world.t
        tr = TileReport(row=tile.row, col=tile.col, reasons=tile.reasons,
                        wall_cell=_truth_cell(world, tile.world_T_tile[:3, 3]))
        report.tiles.append(tr)
        steps.logs = tr.steps
        hole = lattice_pose(before.tiles, (tile.row, tile.col), w.pitch)
        tr.hole_position = hole[:3, 3]
        try:
            removed = _remove(world, steps, tile, _held_body, tr)
        except mo.MissionStop as exc:
            tr.outcome = f"stopped: {exc}"
            mo.go_home(world)
            raise
        if removed is None:
            tr.outcome = "left in place: the bond did not break at the allowed pull"
            mo.go_home(world)
            tr.sim_time_s = world.t - t0
            continue
        tr.removed_in_bin = world.scene.in_bin(removed)
        new = _set(world, steps, hole, tr, len(report.tiles) - 1)
        mo.go_home(world)
        tr.new_body = new
        tr.sim_time_s = world.t - t0
    after = survey(world.photo_overview(), world.overview, world.world_T_overview, w.tile_size)
    report.after = after
    for tr in report.tiles:
        if tr.new_body is None:
            continue
        _verify(world, after, tr)


def _verify(world, after, tr):
    w = world.spec.wall
    found = after.tile_at(tr.hole_position, w.pitch / 2) if after.ok and after.tiles else None
    if found is None:
        tr.verified, tr.outcome = False, "new tile not found in the lattice"
    else:
        seat = seat_in_lattice(after.tiles, found.corners, (found.row, found.col), w.tile_size, w.pitch,
                               exclude=(found.row, found.col))
        tr.seat_image = seat
        tr.crack_free = found.decision == "ok"
        tr.verified = bool(tr.crack_free and seat is not None)
        tr.outcome = "replaced and verified" if tr.verified else "replaced; the check found a problem"
    tr.seat_truth = truth_seat(world.scene, tr.new_body, tr.wall_cell)


def _truth_cell(world, point):
    """The wall cell nearest a located point: scoring bookkeeping, never used to move."""
    w = world.spec.wall
    keys = [(r, c) for r in range(w.rows) for c in range(w.cols)]
    return min(keys, key=lambda k: float(np.linalg.norm(w.tile_center(*k)[1:] - point[1:])))

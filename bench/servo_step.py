"""Time one servo iteration: eyehand vs Corke's machinevision-toolbox-python, in one run.

    pip install machinevision-toolbox-python   # the peer, for this benchmark only
    python bench/servo_step.py [--repeat 20000]

Rows:
- law only: from the 4 measured corner pixels (and, for IBVS, their depths) to the
  camera twist: features, interaction matrix, pseudo-inverse (IBVS); solvePnP
  IPPE_SQUARE and the c*_T_c law (PBVS).
- full step: the same plus projecting the 4 points from the current pose and applying
  the twist to the camera pose, which is what the toolbox's ``IBVS.step`` /
  ``PBVS.step`` do (they also append a history record, without graphics here).
Both sides run the toolbox's canned scenario: 4 points at the corners of a 0.5 m
square, the default 1000×1000 camera (f = 800 px).
"""

from __future__ import annotations

import argparse
import time

from eyehand.servo.features import interaction_matrix, point_features
from eyehand.servo.laws import ibvs_velocity, pbvs_velocity
from eyehand.servo.pose import square_corners, tile_pose_from_corners
from eyehand.servo.se3 import exp_twist, inv_pose, pose_from_translation_theta_u
from eyehand.vision.camera import PinholeCamera

CAM = PinholeCamera(800.0, 800.0, 500.0, 500.0, 1000, 1000)
SIDE = 0.5
C_T_O = pose_from_translation_theta_u([0.2, -0.1, 2.5], [0.1, -0.15, 0.5])
CD_T_O = pose_from_translation_theta_u([0.0, 0.0, 1.5], [0.0, 0.0, 0.0])


def best_of(fn, repeat: int, rounds: int = 7) -> tuple[float, float]:
    """Per-call time (s) as (wall clock, CPU time of this process (all threads)), each the minimum over
    rounds of the mean over ``repeat`` calls. On a machine shared with other jobs the
    wall clock includes time spent descheduled; the process CPU time does not."""
    wall, cpu = [], []
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(repeat):
            fn()
        wall.append((time.perf_counter() - t0) / repeat)
        cpu.append((time.process_time() - c0) / repeat)
    return min(wall), min(cpu)


def eyehand_fns():
    o_P = square_corners(SIDE)
    c_P = o_P @ C_T_O[:3, :3].T + C_T_O[:3, 3]
    uv, Z = CAM.project(c_P), c_P[:, 2]
    cd_P = o_P @ CD_T_O[:3, :3].T + CD_T_O[:3, 3]
    s_star = point_features(CAM, CAM.project(cd_P))

    def ibvs_law():
        s = point_features(CAM, uv)
        return ibvs_velocity(interaction_matrix(s, Z), s - s_star, 0.08)

    def pbvs_law():
        return pbvs_velocity(tile_pose_from_corners(CAM, uv, SIDE), CD_T_O, 0.08)[0]

    state = {"o_T_c": inv_pose(C_T_O)}

    def ibvs_step():
        c_T_o = inv_pose(state["o_T_c"])
        c_P = o_P @ c_T_o[:3, :3].T + c_T_o[:3, 3]
        s = point_features(CAM, CAM.project(c_P))
        v = ibvs_velocity(interaction_matrix(s, c_P[:, 2]), s - s_star, 0.08)
        state["o_T_c"] = state["o_T_c"] @ exp_twist(v)

    def pbvs_step():
        c_T_o = inv_pose(state["o_T_c"])
        uv = CAM.project(o_P @ c_T_o[:3, :3].T + c_T_o[:3, 3])
        v, _ = pbvs_velocity(tile_pose_from_corners(CAM, uv, SIDE), CD_T_O, 0.08)
        state["o_T_c"] = state["o_T_c"] @ exp_twist(v)

    def reset():
        state["o_T_c"] = inv_pose(C_T_O)

    return ibvs_law, pbvs_law, ibvs_step, pbvs_step, reset


def toolbox_fns():
    try:
        from machinevisiontoolbox import IBVS, PBVS, CentralCamera
        from spatialmath import SE3
    except ImportError:
        return None
    P = square_corners(SIDE).T
    cam = CentralCamera.Default()
    ibvs = IBVS(cam, P=P, pose_0=SE3(inv_pose(C_T_O), check=False), pose_d=SE3(inv_pose(CD_T_O), check=False),
                graphics=False, lmbda=0.08, eterm=0.0)
    pbvs = PBVS(CentralCamera.Default(), P=P, pose_0=SE3(inv_pose(C_T_O), check=False),
                pose_d=SE3(CD_T_O, check=False), graphics=False, lmbda=0.08, eterm=0.0)
    return ibvs, pbvs


def main() -> None:
    ap = argparse.ArgumentParser(description="one servo iteration, eyehand vs machinevision-toolbox")
    ap.add_argument("--repeat", type=int, default=20000)
    args = ap.parse_args()
    n = args.repeat
    ibvs_law, pbvs_law, ibvs_step, pbvs_step, reset = eyehand_fns()
    rows = [("IBVS law (4 points, current L)", best_of(ibvs_law, n), None),
            ("PBVS law (IPPE_SQUARE + c*_T_c law)", best_of(pbvs_law, n), None)]
    reset()
    ib = best_of(ibvs_step, n)
    reset()
    pb = best_of(pbvs_step, n)
    peers = toolbox_fns()
    if peers is None:
        print("machinevision-toolbox-python is not installed: pip install machinevision-toolbox-python")
        tb_ib = tb_pb = None
    else:
        ibvs, pbvs = peers
        m = max(200, n // 50)
        ibvs.init()
        tb_ib = best_of(lambda: ibvs.step(0), m)
        pbvs.init()
        tb_pb = best_of(lambda: pbvs.step(0), m)
    rows += [("IBVS full step", ib, tb_ib), ("PBVS full step", pb, tb_pb)]
    print(f"{'iteration (µs per call: wall / process CPU)':44s} {'eyehand':>15s} {'toolbox':>15s} {'ratio (CPU)':>12s}")
    for name, ours, theirs in rows:
        t = f"{theirs[0] * 1e6:7.1f} /{theirs[1] * 1e6:7.1f}" if theirs else f"{'-':>15s}"
        r = f"{theirs[1] / ours[1]:11.1f}x" if theirs else f"{'-':>12s}"
        print(f"{name:44s} {ours[0] * 1e6:7.1f} /{ours[1] * 1e6:7.1f} {t} {r}")


if __name__ == "__main__":
    main()

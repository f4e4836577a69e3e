"""Time one servo iteration: eyehand vs Corke's machinevision-toolbox-python, in one run.

    pip install machinevision-toolbox-python   # the peer, for this benchmark only
    python bench/servo_step.py [--repeat 20000]

Rows:
- law only: from the 4 measured corner pixels (and, for IBVS, their depths) to the
  camera twist: features, interaction matrix, pseudo-inverse (IBVS); solvePnP
  IPPE_SQUARE and the c*_T_c law (PBVS).
- full step, the like-for-like row: what the toolbox's ``IBVS.step`` / ``PBVS.step`` do
  — project the 4 points from the current pose, features, interaction matrix with the
  true depths (IBVS) or the pose from the points (PBVS), the law, the twist applied to
  the camera pose, a history record appended — without graphics, on both sides.
Both sides run the toolbox's canned scenario: 4 points at the corners of a 0.5 m
square, the default 1000×1000 camera (f = 800 px). The full steps of eyehand and of
the toolbox are timed in alternating rounds, so both see the same machine load; each
figure is the best round.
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


def _round(fn, repeat: int) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat, (time.process_time() - c0) / repeat


def best_of(fn, repeat: int, rounds: int = 7) -> tuple[float, float]:
    """Per-call time (s) as (wall clock, CPU time of this process (all threads)), each the minimum over
    rounds of the mean over ``repeat`` calls. On a machine shared with other jobs the
    wall clock includes time spent descheduled; the process CPU time does not."""
    times = [_round(fn, repeat) for _ in range(rounds)]
    return min(t[0] for t in times), min(t[1] for t in times)


def best_of_alternating(fns, repeats, rounds: int = 7) -> list[tuple[float, float]]:
    """:func:`best_of` for several functions, timed in turn within each round."""
    times = [[] for _ in fns]
    for _ in range(rounds):
        for k, (fn, n) in enumerate(zip(fns, repeats)):
            times[k].append(_round(fn, n))
    return [(min(t[0] for t in ts), min(t[1] for t in ts)) for ts in times]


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

    state = {"o_T_c": inv_pose(C_T_O), "history": []}

    def ibvs_step():
        c_T_o = inv_pose(state["o_T_c"])
        c_P = o_P @ c_T_o[:3, :3].T + c_T_o[:3, 3]
        uv = CAM.project(c_P)
        s = point_features(CAM, uv)
        e = s - s_star
        v = ibvs_velocity(interaction_matrix(s, c_P[:, 2]), e, 0.08)
        state["o_T_c"] = state["o_T_c"] @ exp_twist(v)
        state["history"].append((uv, v, e))

    def pbvs_step():
        c_T_o = inv_pose(state["o_T_c"])
        uv = CAM.project(o_P @ c_T_o[:3, :3].T + c_T_o[:3, 3])
        v, e = pbvs_velocity(tile_pose_from_corners(CAM, uv, SIDE), CD_T_O, 0.08)
        state["o_T_c"] = state["o_T_c"] @ exp_twist(v)
        state["history"].append((uv, v, e))

    def reset():
        state["o_T_c"] = inv_pose(C_T_O)
        state["history"] = []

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
    ap.add_argument("--rounds", type=int, default=7,
                    help="rounds per figure, the best kept; on a loaded machine many short rounds "
                    "(--rounds 30 --repeat 2000) find the undisturbed slices")
    args = ap.parse_args()
    n, rounds = args.repeat, args.rounds
    ibvs_law, pbvs_law, ibvs_step, pbvs_step, reset = eyehand_fns()
    rows = [("IBVS law (4 points, current L)", best_of(ibvs_law, n, rounds), None),
            ("PBVS law (IPPE_SQUARE + c*_T_c law)", best_of(pbvs_law, n, rounds), None)]
    peers = toolbox_fns()
    reset()
    if peers is None:
        print("machinevision-toolbox-python is not installed: pip install machinevision-toolbox-python")
        ib, pb = best_of_alternating([ibvs_step, pbvs_step], [n // 10, n // 10], rounds)
        tb_ib = tb_pb = None
    else:
        ibvs, pbvs = peers
        m = max(200, n // 50)
        ibvs.init()
        pbvs.init()
        # A step costs the same wherever the camera is, so both sides may run on past
        # convergence; eyehand gets more calls per round because each is shorter.
        k = max(m, n // 10)
        ib, tb_ib, pb, tb_pb = best_of_alternating(
            [ibvs_step, lambda: ibvs.step(0), pbvs_step, lambda: pbvs.step(0)], [k, m, k, m], rounds)
    rows += [("IBVS full step", ib, tb_ib), ("PBVS full step", pb, tb_pb)]
    print(f"{'iteration (µs per call: wall / process CPU)':44s} {'eyehand':>15s} {'toolbox':>15s} {'ratio (CPU)':>12s}")
    for name, ours, theirs in rows:
        t = f"{theirs[0] * 1e6:7.1f} /{theirs[1] * 1e6:7.1f}" if theirs else f"{'-':>15s}"
        r = f"{theirs[1] / ours[1]:11.1f}x" if theirs else f"{'-':>12s}"
        print(f"{name:44s} {ours[0] * 1e6:7.1f} /{ours[1] * 1e6:7.1f} {t} {r}")


if __name__ == "__main__":
    main()

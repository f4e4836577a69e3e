"""Image-in-the-loop rate: servo iterations per second with a rendered 640×480 image.

    python bench/servo_rendered.py [--runs 5]

Each iteration renders the tile (``render_plane``, 2× supersampled for area sampling),
detects its corners (``detect_quad_corners``), estimates depths/pose with solvePnP and
computes the twist. Reported as iterations per second of wall-clock and of process
CPU time, beside the exact-projection loop for scale. The issue's target: ≥ 200 it/s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from eyehand.servo.se3 import pose_from_translation_theta_u
from eyehand.servo.sim import ServoConfig, run_servo


def rate(config, runs):
    start = pose_from_translation_theta_u([0.05, -0.03, 0.45], np.radians([5, -5, 20]))
    goal = pose_from_translation_theta_u([0, 0, 0.3], [0, 0, 0])
    best = (0.0, 0.0)
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_servo(start, goal, config)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best = max(best[0], (r.iterations + 1) / wall), max(best[1], (r.iterations + 1) / cpu)
    return best, r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    print(f"{'loop (640x480)':28s} {'it/s wall':>10s} {'it/s CPU':>10s} {'iterations':>11s}")
    for law in ("ibvs", "pbvs"):
        for image in ("exact", "rendered"):
            (w, c), r = rate(ServoConfig(law=law, image=image, record=False), args.runs)
            print(f"{law.upper() + ', ' + image:28s} {w:10.0f} {c:10.0f} {r.iterations:11d}")


if __name__ == "__main__":
    main()

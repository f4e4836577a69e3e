"""``eyehand replace``: the tile-replacement mission on a seeded simulated wall.

Survey (overview photo, ``inspect_image`` decides) → remove (PBVS, grasp, force-watched
pull, bin) → set (magazine tile, align on the hole's lattice, press, release) → verify
(photo, inspect again, seat error from the image and from the simulation's truth).
Writes report.json, report.html and replace.gif into ``--out``. Units at this edge: mm.
"""

from __future__ import annotations

import argparse
import json
import sys

BACKENDS = ("pybullet", "kinematic", "firmata", "feetech")


def _tile_mm(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 20.0 <= v <= 40.0:
        raise argparse.ArgumentTypeError(f"tile size must be 20..40 mm, got {text!r}")
    return v


def _cracked(text: str) -> int:
    if text not in ("1", "2", "3", "4"):
        raise argparse.ArgumentTypeError(f"--cracked must be 1..4, got {text!r}")
    return int(text)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "replace", help="the tile-replacement mission (survey, remove, set, verify)",
        description=__doc__.split("\n\n")[1], allow_abbrev=False)
    parser.add_argument("--seed", type=int, default=0, help="wall seed (default 0)")
    parser.add_argument("--sample", action="store_true",
                        help="one cracked tile on a 3x5 wall of 35 mm tiles (the quickest run)")
    parser.add_argument("--tile-size", type=_tile_mm, default=None, metavar="MM",
                        help="tile side in mm, 20..40 (default: drawn from 25/30/35 by the seed)")
    parser.add_argument("--cracked", type=_cracked, default=None, metavar="N",
                        help="number of cracked tiles, 1..4 (default: drawn by the seed)")
    parser.add_argument("--backend", choices=BACKENDS, default="pybullet",
                        help="pybullet (contacts, forces), kinematic (fast, no contact), or firmata/feetech: "
                             "the kinematic mission with every joint target streamed to real servos")
    parser.add_argument("--port", default=None, help="serial port for --backend firmata|feetech")
    parser.add_argument("--calibration", default=None, help="servo calibration file (firmata|feetech)")
    parser.add_argument("--no-realism", action="store_true",
                        help="turn off camera noise and motion blur, encoder ticks and the 1 ms delay")
    parser.add_argument("--no-gif", action="store_true", help="do not record the animation")
    parser.add_argument("--out", default="replace_out", help="output folder (default replace_out)")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    from eyehand.loops.replace import run_mission
    from eyehand.loops.replace_report import write_reports
    from eyehand.loops.replace_scene import random_mission
    from eyehand.loops.replace_world import Realism

    if args.backend in ("firmata", "feetech") and not args.port:
        print(f"eyehand replace: --port is required with --backend {args.backend}", file=sys.stderr)
        return 2
    size = None if args.tile_size is None else args.tile_size / 1e3
    if args.sample:
        spec = random_mission(args.seed, tile_size=size or 0.035, n_cracked=1)
    else:
        spec = random_mission(args.seed, tile_size=size, n_cracked=args.cracked)
    mirror = None
    backend = args.backend
    if backend in ("firmata", "feetech"):
        from eyehand.cli.arm_hw import make_backend

        ns = argparse.Namespace(backend=backend, calibration=args.calibration, dry_run=False, port=args.port,
                                relax_on_fault=False)
        try:
            mirror = make_backend(ns)
            mirror.connect()
        except (ValueError, OSError, RuntimeError) as exc:
            print(f"eyehand replace: {backend} on {args.port}: {exc}", file=sys.stderr)
            return 2
        backend = "kinematic"
    frames = []
    last = [-1.0]

    def on_frame(world):
        if not args.no_gif and world.t - last[0] >= 1.0:
            last[0] = world.t
            frames.append(world.frame(240))

    report = run_mission(spec, backend=backend, realism=Realism.off() if args.no_realism else Realism(),
                         mirror=mirror, on_frame=on_frame, progress=lambda m: print(m, file=sys.stderr))
    if mirror is not None:
        mirror.close()
    paths = write_reports(report, args.out, frames)
    data = report.to_dict()
    print(json.dumps({"stop_reason": data["stop_reason"], "score": data["score_against_truth"],
                      "sim_time_s": data["sim_time_s"], "wall_clock_s": data["wall_clock_s"],
                      "tiles": [{k: t[k] for k in ("lattice", "outcome", "peak_pull_n", "seat_image", "seat_truth")}
                                for t in data["tiles"]], "files": paths}, indent=1))
    return 0 if data["stop_reason"] is None else 1

"""``eyehand arm info|fk|ik|maps|track``: the arm model, kinematics and control studies.

Units at this edge: millimetres and degrees on the command line and in plain output; the
JSON output keeps SI (m, rad) next to the converted values where both are useful. Vector
options take comma-separated numbers, a leading minus included (``--joints -10,20,30,0,0``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

SCHEMA_VERSION = 1
# The library's choices, spelled here so that building the parser needs no Pinocchio
# (tests/cli/test_grammar.py checks they match eyehand.robot).
CONTROLLERS = ("pd", "ctc", "smc", "ctc+dob", "smc+dob")
OBSERVED_CONTROLLERS = ("ctc+eso", "smc+eso")
PLANTS = ("pinocchio", "pybullet")
SCENARIOS = ("benchmark", "wall")
SENSING = ("ideal", "real")


def _vector(n: int, what: str):
    def parse(text: str):
        import numpy as np

        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated {what}, got {text!r}") from None
        if len(vals) != n or not all(math.isfinite(v) for v in vals):
            raise argparse.ArgumentTypeError(f"expected {n} finite comma-separated {what}, got {text!r}")
        return np.array(vals)

    return parse


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _emit(args, payload: dict, lines: list[str]) -> None:
    if args.json:
        print(json.dumps({"schema_version": SCHEMA_VERSION, **payload}, indent=2))
    else:
        print("\n".join(lines))


def _deg(x) -> list:
    import numpy as np

    return [round(float(v), 6) for v in np.degrees(x)]


def cmd_info(args) -> int:
    import numpy as np

    from eyehand.robot import dh, model

    payload = {
        "urdf": str(model.urdf_path(args.rail)),
        "joints": [{"name": n, "lower_deg": float(np.degrees(lo)), "upper_deg": float(np.degrees(hi)),
                    "lower_rad": float(lo), "upper_rad": float(hi),
                    "torque_limit_Nm": float(t), "velocity_limit_rad_s": float(v)}
                   for n, (lo, hi), t, v in zip(model.JOINT_NAMES, model.JOINT_LIMITS,
                                                model.TORQUE_LIMITS, model.VELOCITY_LIMITS)],
        "gripper_limits_rad": list(model.GRIPPER_LIMITS),
        "joint_offsets_m": model.JOINT_OFFSETS.tolist(),
        "tool_offset_m": model.TOOL_OFFSET,
        "link_masses_kg": model.LINK_MASSES,
        "total_mass_kg": model.TOTAL_MASS,
        "armature_kg_m2": model.ARMATURE, "damping_Nms_rad": model.DAMPING,
        "friction_Nm": model.FRICTION,
        "dh_table": [{"a_m": a, "alpha_rad": al, "d_m": d, "theta_offset_rad": th}
                     for a, al, d, th in dh.DH_TABLE.tolist()],
        "rail": ({"joint": model.RAIL_JOINT_NAME, "limits_m": list(model.RAIL_LIMITS)}
                 if args.rail else None),
    }
    lines = [f"URDF: {payload['urdf']}", f"total mass {model.TOTAL_MASS:.3f} kg, "
             f"armature {model.ARMATURE} kg·m², damping {model.DAMPING} N·m·s/rad, "
             f"friction {model.FRICTION} N·m", "joint            limits (deg)        torque  speed"]
    for j in payload["joints"]:
        lines.append(f"{j['name']:<16} {j['lower_deg']:8.2f} {j['upper_deg']:8.2f}   "
                     f"{j['torque_limit_Nm']:5.2f}  {j['velocity_limit_rad_s']:4.1f}")
    lines.append("DH (standard): a (mm)  alpha (deg)  d (mm)  theta offset (deg)")
    for a, al, d, th in dh.DH_TABLE:
        lines.append(f"  {a * 1e3:8.1f} {np.degrees(al):8.1f} {d * 1e3:8.1f} {np.degrees(th):8.1f}")
    if args.rail:
        lines.append(f"rail: prismatic along base y, {model.RAIL_LIMITS} m")
    _emit(args, payload, lines)
    return 0


def cmd_fk(args) -> int:
    import numpy as np

    from eyehand.robot import ik_analytic, model
    from eyehand.robot.kinematics import ArmKinematics

    q = np.radians(args.joints)
    if not model.within_limits(q):
        print(f"eyehand arm fk: --joints {args.joints.tolist()} deg outside the joint limits "
              f"{np.degrees(model.JOINT_LIMITS).round(2).tolist()} deg", file=sys.stderr)
        return 2
    kin = ArmKinematics()
    base_T_tool = kin.pose(q)
    p, pitch, roll = ik_analytic.task_from_pose(base_T_tool)
    sing = kin.singularity(q)
    payload = {"joints_deg": args.joints.tolist(), "base_T_tool": base_T_tool.tolist(),
               "position_mm": (p * 1e3).tolist(), "pitch_deg": math.degrees(pitch),
               "roll_deg": math.degrees(roll), "singularity": sing.to_dict()}
    lines = [f"tool position (mm): {np.round(p * 1e3, 3).tolist()}",
             f"pitch {math.degrees(pitch):.3f} deg, roll {math.degrees(roll):.3f} deg",
             f"sigma_min {sing.sigma_min:.4g}, sqrt(det JJ^T) {sing.sqrt_det_jjt:.4g}"
             + ("  NEAR SINGULAR" if sing.near_singular else "")]
    _emit(args, payload, lines)
    return 0


def cmd_ik(args) -> int:
    import numpy as np

    from eyehand.robot import ik_analytic
    from eyehand.robot.kinematics import ArmKinematics

    p = args.xyz / 1e3
    pitch, roll = math.radians(args.pitch), math.radians(args.roll)
    sol = ik_analytic.solve(p, pitch, roll)
    payload = {"target": {"position_mm": args.xyz.tolist(), "pitch_deg": args.pitch,
                          "roll_deg": args.roll},
               "analytic": {"solutions_deg": [_deg(s) for s in sol.solutions],
                            "branches": list(sol.branches), "reason": sol.reason}}
    lines = ([f"{b:<11} {np.round(np.degrees(s), 4).tolist()}" for b, s in zip(sol.branches, sol.solutions)]
             or [f"no solution: {sol.reason}"])
    if args.numeric:
        kin = ArmKinematics()
        res = kin.solve_ik(ik_analytic.pose_from_task(p, pitch, roll), rng=np.random.default_rng(args.seed))
        payload["numeric"] = {**res.to_dict(), "q_deg": _deg(res.q)}
        lines.append(f"numeric (DLS): {'ok' if res.success else 'FAILED'} "
                     f"{np.round(np.degrees(res.q), 4).tolist()} "
                     f"pos err {res.position_error:.2e} m, {res.iterations} iterations")
    _emit(args, payload, lines)
    return 0 if sol.ok else 1


def cmd_maps(args) -> int:
    from eyehand.robot.workspace import reachable_workspace, workspace_map

    if args.n < 2:
        print(f"eyehand arm maps: --n must be >= 2, got {args.n}", file=sys.stderr)
        return 2
    planes = ("xy", "xz") if args.plane == "both" else (args.plane,)
    pitch = None if args.pitch is None else math.radians(args.pitch)
    level = None if args.level is None else args.level / 1e3
    maps = [workspace_map(pl, level=level, extent=args.extent / 1e3, n=args.n, pitch=pitch)
            for pl in planes]
    ws = reachable_workspace(20000, seed=0)
    figure = None
    if args.plots:
        from eyehand.robot.plots import plot_workspace_maps

        figure = plot_workspace_maps(maps, Path(args.plots) / "workspace_maps.png", ws)
    payload = {"maps": [m.to_dict() for m in maps], "workspace": ws.to_dict(),
               "figure": None if figure is None else str(figure)}
    lines = [f"{m.plane}: reachable {m.reachable_fraction:.1%} of the grid, max manipulability "
             f"{d.get('max_manipulability', float('nan')):.4g} at {d.get('max_manipulability_at_m')}, "
             f"mean dexterity {d.get('mean_dexterity', float('nan')):.3f}"
             for m, d in zip(maps, payload["maps"])]
    lines.append(f"max reach from the shoulder {ws.max_reach_from_shoulder * 1e3:.1f} mm"
                 + (f"; figure {figure}" if figure else ""))
    _emit(args, payload, lines)
    return 0


def cmd_track(args) -> int:
    from eyehand.robot.tracking import run_tracking

    if args.payload_kg is not None and not args.payload_kg >= 0:
        print(f"eyehand arm track: --payload-kg must be >= 0, got {args.payload_kg}", file=sys.stderr)
        return 2
    if args.gui and args.plant != "pybullet":
        print("eyehand arm track: --gui needs --plant pybullet", file=sys.stderr)
        return 2
    run = run_tracking(args.controller, plant=args.plant, scenario=args.scenario,
                       payload_kg=args.payload_kg, gui=args.gui, sensing=args.sensing)
    r = run.result
    payload = {"result": r.to_dict()}
    if args.plots:
        from eyehand.robot.plots import plot_tracking

        png = Path(args.plots) / f"track_{r.controller}_{r.plant}_{r.scenario}_{args.sensing}.png"
        payload["figure"] = str(plot_tracking(run, png, f"{r.controller} on {r.plant}, {r.scenario}"))
    lines = [f"{r.controller} on {r.plant} ({r.scenario}, {args.sensing} sensing, payload {r.payload_kg} kg): "
             f"RMS {r.rms_deg:.4g} deg, max {r.max_deg:.4g} deg, tool RMS {r.tool_rms_mm:.4g} mm, "
             f"max {r.tool_max_mm:.4g} mm",
             "per joint RMS (deg): " + ", ".join(f"{v:.4g}" for v in r.rms_deg_per_joint),
             "peak torque (N·m): " + ", ".join(f"{v:.3g}" for v in r.peak_torque_nm)
             + ("" if r.torque_limit_respected else "  LIMIT EXCEEDED")]
    if args.plots:
        lines.append(f"figure {payload['figure']}")
    _emit(args, payload, lines)
    return 0


def add_commands(subparsers) -> None:
    """Add info, fk, ik, maps and track to the ``eyehand arm`` sub-parsers."""
    def leaf(name, help_, func):
        parser = subparsers.add_parser(name, help=help_, description=help_)
        parser.add_argument("--json", action="store_true", help="print JSON")
        parser.set_defaults(func=func)
        return parser

    info = leaf("info", "joint names, limits, lengths, masses, DH table of the arm model", cmd_info)
    info.add_argument("--rail", action="store_true", help="the variant with the rail under the base")

    fk = leaf("fk", "tool pose and singularity measures at a joint configuration", cmd_fk)
    fk.add_argument("--joints", type=_vector(5, "joint angles in degrees"), required=True,
                    metavar="Q1,Q2,Q3,Q4,Q5", help="joint angles (deg)")

    ik = leaf("ik", "every closed-form IK solution of a tool target (and optionally DLS)", cmd_ik)
    ik.add_argument("--xyz", type=_vector(3, "coordinates in mm"), required=True, metavar="X,Y,Z",
                    help="tool point in the base frame (mm)")
    ik.add_argument("--pitch", type=_finite, default=0.0,
                    help="tool pitch (deg): 0 horizontal outward, 90 pointing down")
    ik.add_argument("--roll", type=_finite, default=0.0, help="tool roll (deg)")
    ik.add_argument("--numeric", action="store_true", help="also run damped-least-squares IK")
    ik.add_argument("--seed", type=int, default=0, help="seed of the numeric IK's restarts")

    maps = leaf("maps", "manipulability and dexterity maps over the workspace (PNG)", cmd_maps)
    maps.add_argument("--plane", choices=("xy", "xz", "both"), default="both",
                      help="the horizontal X–Y plane, the vertical X–Z plane, or both (default both)")
    maps.add_argument("--level", type=_finite, default=None,
                      help="z of the X–Y plane or y of the X–Z plane (mm); shoulder height / 0")
    maps.add_argument("--extent", type=_finite, default=450.0, help="half-width of the grid (mm)")
    maps.add_argument("--n", type=int, default=91, help="grid points per side (default 91)")
    maps.add_argument("--pitch", type=_finite, default=None,
                      help="fixed tool pitch (deg); default: best pitch at each point")
    maps.add_argument("--plots", default=None, metavar="DIR",
                      help="write workspace_maps.png into DIR (created); no figure without it")

    track = leaf("track", "run a tracking controller on a plant and report its errors", cmd_track)
    track.add_argument("--controller", choices=CONTROLLERS + OBSERVED_CONTROLLERS, default="smc+dob",
                       help="+dob: disturbance observer on measured velocities; +eso: extended state "
                       "observer with delay compensation, for --sensing real (default smc+dob)")
    track.add_argument("--plant", choices=PLANTS, default="pinocchio",
                       help="simulated arm the controller drives (default pinocchio)")
    track.add_argument("--scenario", choices=SCENARIOS, default="benchmark",
                       help="reference trajectory (default benchmark)")
    track.add_argument("--sensing", choices=SENSING, default="ideal",
                       help="ideal: exact instant joint states; real: 4096-tick positions 1 ms old "
                       "(the STS3215 at 1 kHz) (default ideal)")
    track.add_argument("--payload-kg", type=_finite, default=None,
                       help="payload at the tool, unknown to the controller (default 0.15)")
    track.add_argument("--gui", action="store_true",
                       help="watch the PyBullet plant in a window (needs a display)")
    track.add_argument("--plots", default=None, metavar="DIR",
                       help="write desired vs actual, errors and torques as a PNG into DIR (created)")

"""``eyehand arm``: the model side (info, fk, ik, maps, track) and the hardware side
(move, home, calibrate, ports) live in two modules; this one only joins them."""

from __future__ import annotations

import importlib


def register(subparsers) -> None:
    parser = subparsers.add_parser("arm", help="the 5-DOF arm: kinematics, control, hardware")
    sub = parser.add_subparsers(dest="arm_command", metavar="COMMAND")
    sub.required = True
    for name in ("arm_model", "arm_hw"):
        importlib.import_module(f"eyehand.cli.{name}").add_commands(sub)

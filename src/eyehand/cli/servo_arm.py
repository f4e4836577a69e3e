"""``eyehand servo arm``: placeholder until eyehand.loops.servo_arm lands."""

from __future__ import annotations

import sys


def add_arguments(parser) -> None:
    parser.add_argument("--backend", choices=("kinematic", "pybullet"), default="kinematic")
    parser.add_argument("--json", action="store_true")


def run(args) -> int:
    print("eyehand servo arm: not available yet", file=sys.stderr)
    return 2

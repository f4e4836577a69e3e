"""The ``eyehand`` command: everything that moves (``arm``, ``servo``, ``juggle``).

Each group lives in its own module ``eyehand.cli.<group>`` exposing
``register(subparsers)``, which adds its sub-parser and sets ``func(args) -> int``
on every leaf command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from eyehand import __version__
from eyehand.cli._run import Parser, attach_parsers, run_command

GROUPS = ("arm", "servo", "juggle", "replace")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="eyehand", description="Arm kinematics and control, visual servoing, juggling.",
                    epilog="Exit codes and option grammar: docs/cli.md")
    parser.add_argument("--version", action="version", version=f"eyehand {__version__}")
    sub = parser.add_subparsers(dest="group", metavar="{" + ",".join(GROUPS) + "}")
    sub.required = True
    for group in GROUPS:
        importlib.import_module(f"eyehand.cli.{group}").register(sub)
    return attach_parsers(parser)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(args, "eyehand")


if __name__ == "__main__":
    sys.exit(main())

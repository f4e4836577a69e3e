"""The ``inspect`` command: photos of tiled walls to per-tile crack reports.

Also reachable as ``python -m eyehand.inspect``.
"""

from __future__ import annotations

import argparse
import sys

from eyehand import __version__
from eyehand.cli import inspect_eval


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="inspect", description="Tile-wall crack inspection.")
    parser.add_argument("--version", action="version", version=f"eyehand {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{run,eval,synth}")
    sub.required = True
    inspect_eval.add_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("inspect: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

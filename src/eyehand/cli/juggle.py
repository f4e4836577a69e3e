"""``eyehand juggle``: placeholder until the group is built."""

from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser("juggle", help="juggle commands")
    parser.set_defaults(func=lambda args: parser.print_help() or 2)

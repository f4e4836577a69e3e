"""Commands of ``eyehand arm`` (placeholder until built)."""

from __future__ import annotations


def add_commands(subparsers) -> None:
    """Add this module's commands to the ``eyehand arm`` sub-parsers."""

"""``inspect eval`` (placeholder until built)."""

from __future__ import annotations


def add_command(subparsers) -> None:
    """Add ``eval`` to the ``inspect`` sub-parsers."""

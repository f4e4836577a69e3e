"""What every command does around its work: Ctrl-C and closed pipes end it quietly."""

from __future__ import annotations

import os
import sys


def run_command(args, prog: str) -> int:
    """Call ``args.func(args)`` and turn its result into an exit code."""
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into a reader that stopped early (`| head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0

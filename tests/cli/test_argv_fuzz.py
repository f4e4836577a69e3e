"""Fuzzing the argument parsers of ``inspect`` and ``eyehand``: any argv exits 0 (help,
version) or 2 (usage error) or parses, never a traceback.

Only parsing is fuzzed (``parser.parse_args``), not the commands themselves, which would
read files and run simulations. The vocabulary (subcommands, options, choices) is read
off the parsers, so it follows them as they change. CI runs a fixed, seeded subset
(``FUZZ``); ``bench/fuzz.py`` runs the same checks with 10 000+ examples (``TARGETS``).
"""

from __future__ import annotations

import argparse
import contextlib
import io

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from eyehand.cli import inspect as inspect_cli
from eyehand.cli import main as eyehand_cli

FUZZ = settings(derandomize=True, max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def _walk(parser: argparse.ArgumentParser, path=()):
    """Yield (subcommand path, parser) for the parser and every sub-parser below it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, path + (name,))


def _vocabulary(parser):
    paths, words = [], set()
    for path, p in _walk(parser):
        paths.append(list(path))
        for action in p._actions:
            words.update(action.option_strings)
            if action.choices and not isinstance(action, argparse._SubParsersAction):
                words.update(str(c) for c in action.choices)
    return paths, sorted(words)


# Values that parsers get wrong: negative and odd numbers, lists, empty and odd text.
VALUES = ["0", "1", "-1", "-0.1", "1e9", "-1e-9", "nan", "inf", "-inf", "0x10", "1,2,3",
          "-0.1,0.2,-0.3", "1,,2", ",", "", " ", "-", "--", "=", "a b", "%s", "é", "\x00x", "9" * 40]


def argv_strategy(parser):
    paths, words = _vocabulary(parser)
    token = st.one_of(st.sampled_from(words), st.sampled_from(VALUES),
                      st.text(max_size=12),
                      st.tuples(st.sampled_from(words), st.sampled_from(VALUES)).map("=".join))
    return st.builds(lambda path, rest: path + rest, st.sampled_from(paths), st.lists(token, max_size=8))


def check_parse(parser, argv) -> None:
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            parser.parse_args(argv)
    except SystemExit as exc:
        assert exc.code in (0, 2, None), (argv, exc.code, err.getvalue()[-300:])
        if exc.code == 2:
            # One clear line naming the problem after the usage, not a traceback.
            assert "error:" in err.getvalue() and "Traceback" not in err.getvalue(), err.getvalue()


# Built once: parse_args leaves a parser as it was, and building eyehand's takes long.
INSPECT, EYEHAND = inspect_cli.build_parser(), eyehand_cli.build_parser()
inspect_argv, eyehand_argv = argv_strategy(INSPECT), argv_strategy(EYEHAND)


def check_inspect(argv):
    check_parse(INSPECT, argv)


def check_eyehand(argv):
    check_parse(EYEHAND, argv)


@FUZZ
@given(inspect_argv)
def test_fuzz_inspect_argv(argv):
    check_inspect(argv)


@FUZZ
@given(eyehand_argv)
def test_fuzz_eyehand_argv(argv):
    check_eyehand(argv)


TARGETS = {
    "inspect argument parser": (inspect_argv, check_inspect),
    "eyehand argument parser": (eyehand_argv, check_eyehand),
}

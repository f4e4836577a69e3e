"""``eyehand replace``: bad input is one clear line and exit 2; no mission runs."""

import pytest

from eyehand.cli.main import main


@pytest.mark.parametrize("argv, needle", [
    (["replace", "--tile-size", "5"], "tile size must be 20..40 mm"),
    (["replace", "--cracked", "7"], "--cracked must be 1..4"),
    (["replace", "--max-tiles", "0"], "whole number >= 1"),
    (["replace", "--backend", "serial"], "invalid choice"),
    (["replace", "--fault", "fire"], "invalid choice"),
])
def test_usage_errors_exit_2_with_one_line(argv, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert needle in err[-1]


def test_serial_backend_needs_a_port(capsys):
    assert main(["replace", "--backend", "firmata"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["eyehand replace: --port is required with --backend firmata"]

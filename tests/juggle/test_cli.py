import json

import pytest

from eyehand.cli.main import main


def test_flight_json(capsys):
    assert main(["juggle", "flight", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema_version"] == 1
    for row in out["vertical_max_error_m"]:
        assert row["rk4"] < 1e-9 and row["dop853"] < 1e-9 and row["iterative"] > 1e-4


def test_flight_single_throw_text(capsys):
    assert main(["juggle", "flight", "--speed", "4", "--angle-deg", "80"]) == 0
    assert "rk4" in capsys.readouterr().out


@pytest.mark.parametrize("argv, word", [
    (["juggle", "flight", "--cd", "2"], "--cd"),
    (["juggle", "flight", "--dt-ms", "0"], "--dt-ms"),
    (["juggle", "sim", "--duration", "0"], "--duration"),
    (["juggle", "track", "--frames", "0"], "--frames"),
])
def test_bad_input_exits_2_with_message(argv, word, capsys):
    assert main(argv) == 2
    assert word in capsys.readouterr().err


def test_track_json(capsys):
    assert main(["juggle", "track", "--frames", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 4 and "radius_bias_px" in out

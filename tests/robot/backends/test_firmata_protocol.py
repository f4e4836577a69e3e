"""Firmata message bytes against the protocol's reference packets, the parser's resync on
garbage, and the calibration file."""

from __future__ import annotations

import random

import numpy as np
import pytest

from eyehand.robot import model
from eyehand.robot.backends import firmata_protocol as F
from eyehand.robot.backends.calibration import (
    CalibrationError,
    default_path,
    dumps_calibration,
    load_calibration,
    parse_calibration,
    save_calibration,
    with_zero,
)


def test_reference_bytes_from_hardware_doc():
    # HARDWARE.md's table (Firmata protocol.md / servos.md).
    assert F.extended_analog(9, 2000) == bytes.fromhex("f06f09500ff7")
    assert F.analog_message(9, 90) == bytes.fromhex("e95a00")
    assert F.servo_config(9, 544, 2400) == bytes([0xF0, 0x70, 9, 544 & 0x7F, 544 >> 7,
                                                  2400 & 0x7F, 2400 >> 7, 0xF7])
    assert F.pin_state_query(9) == bytes.fromhex("f06d09f7")
    assert F.report_firmware() == bytes.fromhex("f079f7")
    assert F.set_pin_mode(9, F.MODE_SERVO) == bytes.fromhex("f40904")
    assert F.FirmataParser().feed(bytes.fromhex("f06e0904500ff7")) == [F.PinState(9, 4, 2000)]


def test_pyfirmata2_encodes_the_same_servo_config():
    pf = pytest.importorskip("pyfirmata2.util", reason="pyfirmata2 (test extra) missing")
    rng = random.Random(0)
    for _ in range(1000):
        lo, hi = rng.randrange(1 << 14), rng.randrange(1 << 14)
        pin = rng.randrange(128)
        ours = F.servo_config(pin, lo, hi)
        theirs = bytes([F.START_SYSEX, F.SERVO_CONFIG, pin]) + bytes(
            pf.to_two_bytes(lo) + pf.to_two_bytes(hi)) + bytes([F.END_SYSEX])
        assert ours == theirs


def _board_stream(rng, n):
    """Messages a board sends, and their bytes (built by hand, not by our encoder)."""
    msgs, stream = [], bytearray()
    for _ in range(n):
        kind = rng.randrange(3)
        if kind == 0:
            pin, v = rng.randrange(20), rng.randrange(1 << 14)
            msgs.append(F.PinState(pin, 4, v))
            stream += bytes([0xF0, 0x6E, pin, 4, v & 0x7F, v >> 7, 0xF7])
        elif kind == 1:
            msgs.append(F.Version(2, rng.randrange(8)))
            stream += bytes([0xF9, 2, msgs[-1].minor])
        else:
            pin, v = rng.randrange(16), rng.randrange(1 << 14)
            msgs.append(F.AnalogValue(pin, v))
            stream += bytes([0xE0 | pin, v & 0x7F, v >> 7])
    return msgs, stream


def test_parser_resynchronises_on_garbage():
    rng = random.Random(1)
    parser = F.FirmataParser()
    got, expected = [], []
    for _ in range(500):
        m, b = _board_stream(rng, 1)
        # Garbage of data bytes (< 0x80) between messages is skipped; a message survives.
        noise = bytes(rng.randrange(0x80) for _ in range(rng.randrange(6)))
        got += parser.feed(noise + b)
        expected += m
    assert got == expected
    assert parser.skipped > 0


def test_parser_drops_a_message_cut_by_a_command_byte():
    parser = F.FirmataParser()
    # A pin-state reply cut short (no END_SYSEX) then a good one: only the good one comes out.
    out = parser.feed(bytes.fromhex("f06e0904") + bytes.fromhex("f06e0a04500ff7"))
    assert out == [F.PinState(10, 4, 2000)]
    # Random high bytes anywhere never crash the parser; the next whole message parses.
    rng = random.Random(2)
    for _ in range(200):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(20)))
        assert parser.feed(junk + bytes([0xF7]) + bytes.fromhex("f90204"))[-1] == F.Version(2, 4)


def test_default_calibrations_load_and_round_trip(tmp_path):
    for backend in ("firmata", "feetech"):
        cal = load_calibration(backend, default_path(backend))
        assert [j.name for j in cal.joints] == list(model.JOINT_NAMES)
        path = save_calibration(cal, tmp_path / f"{backend}.toml")
        again = load_calibration(backend, path)
        assert again.to_dict() | {"source": ""} == cal.to_dict() | {"source": ""}


def test_pulse_mapping_matches_hand_calculation():
    cal = load_calibration("firmata", default_path("firmata"))
    j = cal.joints[0]  # zero 1472 µs, 590.79 µs/rad, limits 544..2400
    assert j.pulse_from_angle(0.0) == 1472
    assert j.pulse_from_angle(0.5) == round(1472 + 0.5 * 590.79)   # 1767
    assert j.pulse_from_angle(-5.0) == 544 and j.pulse_from_angle(5.0) == 2400
    elbow = cal.joints[2]  # direction -1
    assert elbow.pulse_from_angle(0.5) == round(1472 - 0.5 * 590.79)
    assert elbow.angle_from_pulse(elbow.pulse_from_angle(0.3)) == pytest.approx(0.3, abs=1 / 590)


def test_tick_mapping_matches_hand_calculation():
    cal = load_calibration("feetech", default_path("feetech"))
    j = cal.joints[0]
    assert j.ticks_from_angle(np.pi / 2) == 2048 + 1024
    assert j.ticks_from_angle(10.0) == round(2048 + 1.92 * 4096 / (2 * np.pi))  # joint limit


def test_calibration_errors_name_the_field(tmp_path):
    cal = load_calibration("firmata", default_path("firmata"))
    text = dumps_calibration(cal).replace("min_us = 544", "min_us = 500", 1)
    with pytest.raises(CalibrationError, match="shoulder_pan.*544"):
        parse_calibration(__import__("tomllib").loads(text), "firmata", "x.toml")
    text = dumps_calibration(cal).replace("pin = 10", "pin = 11", 1)
    with pytest.raises(CalibrationError, match="share a pin"):
        parse_calibration(__import__("tomllib").loads(text), "firmata", "x.toml")
    with pytest.raises(CalibrationError, match="does not exist"):
        load_calibration("firmata", tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("schema_version = [")
    with pytest.raises(CalibrationError, match="not valid TOML"):
        load_calibration("firmata", tmp_path / "bad.toml")
    assert with_zero(cal, 1, 1500).joints[1].zero_us == 1500.0

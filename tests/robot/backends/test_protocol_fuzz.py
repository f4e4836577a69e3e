"""Fuzzing the Firmata and Feetech reply parsers on random byte streams: never an
exception, bounded buffers (so no hang or unbounded growth), and resync: a valid reply
after garbage is still parsed.

CI runs a fixed, seeded subset (``FUZZ``); ``bench/fuzz.py`` runs the same checks with
10 000+ examples each (``TARGETS`` at the bottom).
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from eyehand.robot.backends import firmata_protocol as F
from eyehand.robot.backends.feetech import protocol as P

FUZZ = settings(derandomize=True, max_examples=150, deadline=None, database=None)

# Bytes biased towards the ones the framings give meaning to, so headers, commands and
# sysex boundaries turn up often, not once in 256.
SPECIAL = (0xFF, 0xF0, 0xF7, 0xF9, 0xE0, 0x90, 0x79, 0x6E, 0x00, 0x02, 0x7F, 0x80)
stream_bytes = st.lists(st.one_of(st.integers(0, 255), st.sampled_from(SPECIAL)), max_size=400).map(bytes)
# Where the stream is cut into reads: a serial port returns whatever has arrived.
cuts = st.lists(st.integers(0, 400), max_size=8)


def _chunks(data: bytes, at: list[int]) -> list[bytes]:
    edges = sorted({0, len(data), *(min(c, len(data)) for c in at)})
    return [data[a:b] for a, b in zip(edges, edges[1:])]


# -- Firmata ------------------------------------------------------------------------------
def _seven_bit_pairs(text: bytes) -> bytes:
    return b"".join(bytes([c & 0x7F, c >> 7]) for c in text)


@st.composite
def firmata_replies(draw):
    """(bytes, expected message): what StandardFirmata sends, built from the protocol
    document's layouts rather than from our encoder (which only writes host messages)."""
    kind = draw(st.sampled_from(("version", "analog", "digital", "firmware", "pin_state")))
    seven = st.integers(0, 127)
    if kind == "version":
        major, minor = draw(seven), draw(seven)
        return bytes([0xF9, major, minor]), F.Version(major, minor)
    if kind in ("analog", "digital"):
        ch, value = draw(st.integers(0, 15)), draw(st.integers(0, (1 << 14) - 1))
        head, cls = (0xE0, F.AnalogValue) if kind == "analog" else (0x90, F.DigitalPort)
        return bytes([head | ch, value & 0x7F, value >> 7]), cls(ch, value)
    if kind == "firmware":
        major, minor = draw(seven), draw(seven)
        name = draw(st.binary(max_size=20))
        return (bytes([0xF0, 0x79, major, minor]) + _seven_bit_pairs(name) + b"\xf7",
                F.Firmware(major, minor, name.decode("latin-1")))
    pin, mode, value = draw(seven), draw(seven), draw(st.integers(0, (1 << 21) - 1))
    payload = bytes([pin, mode, value & 0x7F, (value >> 7) & 0x7F, value >> 14])
    return bytes([0xF0, 0x6E]) + payload + b"\xf7", F.PinState(pin, mode, value)


FIRMATA_TYPES = (F.Version, F.Firmware, F.PinState, F.AnalogValue, F.DigitalPort, F.Sysex)


def check_firmata_random(case) -> None:
    data, at = case
    parser = F.FirmataParser()
    for chunk in _chunks(data, at):
        for msg in parser.feed(chunk):
            assert isinstance(msg, FIRMATA_TYPES)
        assert len(parser._buf) <= F.MAX_SYSEX  # an unended sysex cannot grow without bound
    assert parser.skipped <= len(data)


def check_firmata_resync(case) -> None:
    garbage, (reply, expected), at = case
    parser = F.FirmataParser()
    out = []
    for chunk in _chunks(garbage + reply, at):
        out += parser.feed(chunk)
    # The reply is the last thing on the line, so it is the last message, whole.
    assert out and out[-1] == expected, (out[-3:], expected)


# -- Feetech ------------------------------------------------------------------------------
@st.composite
def feetech_replies(draw):
    servo_id = draw(st.integers(0, P.MAX_ID))
    error = draw(st.integers(0, 255))
    params = draw(st.binary(max_size=8))
    frame = P.encode_packet(servo_id, error, params)
    return frame, P.Packet(servo_id, error, params)


def check_feetech_random(case) -> None:
    data, at = case
    reader = P.PacketReader()
    for chunk in _chunks(data, at):
        for pkt in reader.feed(chunk):
            # Only frames that are valid by the protocol come out, byte for byte.
            assert P.encode_packet(pkt.servo_id, pkt.code, pkt.params) in data
        assert len(reader._buf) < P.MAX_PACKET_LEN  # never more than one frame waits


def _overlapping_frames(out, stream: bytes, start: int) -> bool:
    """Did a frame that passes its checksum start in the garbage and run into the reply?
    Such a frame is valid by the protocol's own rules; no framing can tell it apart."""
    for pkt in out:
        frame = P.encode_packet(pkt.servo_id, pkt.code, pkt.params)
        at = stream.find(frame)
        while at >= 0:
            if at < start < at + len(frame):
                return True
            at = stream.find(frame, at + 1)
    return False


def check_feetech_resync(case) -> None:
    garbage, (reply, expected), at = case
    stream = garbage + reply
    reader = P.PacketReader()
    out = []
    for chunk in _chunks(stream, at):
        out += reader.feed(chunk)
    assert expected in out or _overlapping_frames(out, stream, len(garbage)), (garbage.hex(" "), out)


firmata_random = st.tuples(stream_bytes, cuts)
firmata_resync = st.tuples(stream_bytes, firmata_replies(), cuts)
feetech_random = st.tuples(stream_bytes, cuts)
feetech_resync = st.tuples(stream_bytes, feetech_replies(), cuts)


@FUZZ
@given(firmata_random)
def test_fuzz_firmata_random_stream(case):
    check_firmata_random(case)


@FUZZ
@given(firmata_resync)
def test_fuzz_firmata_resyncs_after_garbage(case):
    check_firmata_resync(case)


@FUZZ
@given(feetech_random)
def test_fuzz_feetech_random_stream(case):
    check_feetech_random(case)


@FUZZ
@given(feetech_resync)
def test_fuzz_feetech_resyncs_after_garbage(case):
    check_feetech_resync(case)


def test_feetech_false_long_header_does_not_hide_the_reply():
    # Found by the fuzzer: garbage ending in FF FF <id> <large length> made the reader wait
    # for a frame that never comes, so the real reply behind it was never returned.
    reply = P.encode_packet(1, 0, b"\x10\x20")
    out = P.PacketReader().feed(b"\xff\xff\x05\xf0" + reply)
    assert out == [P.Packet(1, 0, b"\x10\x20")]


TARGETS = {
    "Firmata parser: random stream": (firmata_random, check_firmata_random),
    "Firmata parser: resync after garbage": (firmata_resync, check_firmata_resync),
    "Feetech reader: random stream": (feetech_random, check_feetech_random),
    "Feetech reader: resync after garbage": (feetech_resync, check_feetech_resync),
}

"""Firmata messages as bytes, and a streaming parser that resynchronises on garbage.

Only what a servo host needs: version and firmware queries, pin modes, SERVO_CONFIG,
EXTENDED_ANALOG and ANALOG writes, PIN_STATE_QUERY, CAPABILITY_QUERY, SYSTEM_RESET.
Multi-byte values travel as 7-bit groups, least significant first.

References
----------
Firmata protocol v2.x, https://github.com/firmata/protocol (``protocol.md``,
``servos.md``); StandardFirmata 2.4 as shipped with the Arduino IDE.
"""

from __future__ import annotations

from dataclasses import dataclass

REPORT_VERSION = 0xF9
START_SYSEX = 0xF0
END_SYSEX = 0xF7
SET_PIN_MODE = 0xF4
SYSTEM_RESET = 0xFF
ANALOG_MESSAGE = 0xE0
DIGITAL_MESSAGE = 0x90
REPORT_FIRMWARE = 0x79
SERVO_CONFIG = 0x70
EXTENDED_ANALOG = 0x6F
PIN_STATE_QUERY = 0x6D
PIN_STATE_RESPONSE = 0x6E
CAPABILITY_QUERY = 0x6B
CAPABILITY_RESPONSE = 0x6C
STRING_DATA = 0x71

PIN_MODES = {"INPUT": 0, "OUTPUT": 1, "ANALOG": 2, "PWM": 3, "SERVO": 4, "I2C": 6,
             "PULLUP": 0x0B}
MODE_SERVO, MODE_OUTPUT = PIN_MODES["SERVO"], PIN_MODES["OUTPUT"]
# A sysex longer than this is a lost END_SYSEX, not a message (StandardFirmata's own
# buffer is 64 bytes; capability responses of big boards reach a few hundred).
MAX_SYSEX = 1024


def seven_bit(value: int, groups: int = 2) -> bytes:
    """``value`` as ``groups`` 7-bit bytes, least significant first."""
    value = int(value)
    if not 0 <= value < 1 << (7 * groups):
        raise ValueError(f"value {value} does not fit in {groups} 7-bit bytes")
    return bytes((value >> (7 * k)) & 0x7F for k in range(groups))


def from_seven_bit(data: bytes) -> int:
    return sum((b & 0x7F) << (7 * k) for k, b in enumerate(data))


def _pin(pin: int) -> int:
    if not 0 <= int(pin) <= 127:
        raise ValueError(f"pin must be 0..127, got {pin}")
    return int(pin)


def sysex(command: int, payload: bytes = b"") -> bytes:
    if any(b > 0x7F for b in payload):
        raise ValueError("sysex payload bytes must be 7-bit")
    return bytes([START_SYSEX, command]) + bytes(payload) + bytes([END_SYSEX])


def report_version() -> bytes:
    return bytes([REPORT_VERSION])


def report_firmware() -> bytes:
    return sysex(REPORT_FIRMWARE)


def set_pin_mode(pin: int, mode: int) -> bytes:
    return bytes([SET_PIN_MODE, _pin(pin), int(mode)])


def servo_config(pin: int, min_us: int, max_us: int) -> bytes:
    """Attach the servo on ``pin`` with pulse limits (µs); also sets mode SERVO."""
    return sysex(SERVO_CONFIG, bytes([_pin(pin)]) + seven_bit(min_us) + seven_bit(max_us))


def extended_analog(pin: int, value: int) -> bytes:
    """Write ``value`` (a pulse in µs for a servo pin) with as few 7-bit groups as fit."""
    groups = max(2, (int(value).bit_length() + 6) // 7)
    return sysex(EXTENDED_ANALOG, bytes([_pin(pin)]) + seven_bit(value, groups))


def analog_message(pin: int, value: int) -> bytes:
    """ANALOG_MESSAGE for pins 0..15, 14-bit value."""
    if not 0 <= int(pin) <= 15:
        raise ValueError(f"ANALOG_MESSAGE addresses pins 0..15, got {pin}")
    return bytes([ANALOG_MESSAGE | int(pin)]) + seven_bit(value)


def pin_state_query(pin: int) -> bytes:
    return sysex(PIN_STATE_QUERY, bytes([_pin(pin)]))


def capability_query() -> bytes:
    return sysex(CAPABILITY_QUERY)


# -- what the board sends ---------------------------------------------------------------
@dataclass(frozen=True)
class Version:
    major: int
    minor: int


@dataclass(frozen=True)
class Firmware:
    major: int
    minor: int
    name: str


@dataclass(frozen=True)
class PinState:
    pin: int
    mode: int
    value: int


@dataclass(frozen=True)
class AnalogValue:
    pin: int
    value: int


@dataclass(frozen=True)
class DigitalPort:
    port: int
    mask: int


@dataclass(frozen=True)
class Sysex:
    """Any other sysex (capability response, string data, ...), raw 7-bit payload."""

    command: int
    payload: bytes


def _decode_sysex(command: int, payload: bytes):
    if command == REPORT_FIRMWARE and len(payload) >= 2:
        name = bytes(from_seven_bit(payload[k:k + 2]) & 0xFF
                     for k in range(2, len(payload) - 1, 2)).decode("latin-1")
        return Firmware(payload[0], payload[1], name)
    if command == PIN_STATE_RESPONSE and len(payload) >= 2:
        return PinState(payload[0], payload[1], from_seven_bit(payload[2:]))
    return Sysex(command, bytes(payload))


class FirmataParser:
    """Feed bytes, get messages. Data bytes with no command before them are skipped, and a
    command byte in the middle of a message abandons that message (Firmata's own rule):
    so a burst of garbage costs at most the messages it overlaps.

    ``skipped`` counts bytes dropped; ``unknown`` counts command bytes it does not know.
    """

    _THREE_BYTE = (REPORT_VERSION, ANALOG_MESSAGE, DIGITAL_MESSAGE)

    def __init__(self) -> None:
        self._cmd: int | None = None
        self._buf = bytearray()
        self.skipped = 0
        self.unknown = 0

    def _abandon(self) -> None:
        if self._cmd is not None:
            self.skipped += 1 + len(self._buf)
        self._cmd, self._buf = None, bytearray()

    def feed(self, data: bytes) -> list:
        out = []
        for b in bytes(data):
            if b & 0x80:
                if b == END_SYSEX and self._cmd == START_SYSEX:
                    if self._buf:
                        out.append(_decode_sysex(self._buf[0], bytes(self._buf[1:])))
                    self._cmd, self._buf = None, bytearray()
                    continue
                self._abandon()
                kind = b & 0xF0 if b < 0xF0 else b
                if kind in self._THREE_BYTE or b == START_SYSEX:
                    self._cmd = b
                else:
                    self.unknown += 1
                    self.skipped += 1
                continue
            if self._cmd is None:
                self.skipped += 1
                continue
            self._buf.append(b)
            if self._cmd == START_SYSEX:
                if len(self._buf) > MAX_SYSEX:
                    self._abandon()
                continue
            if len(self._buf) == 2:
                cmd, (lo, hi) = self._cmd, self._buf
                if cmd == REPORT_VERSION:
                    out.append(Version(lo, hi))
                elif cmd & 0xF0 == ANALOG_MESSAGE:
                    out.append(AnalogValue(cmd & 0x0F, lo | hi << 7))
                else:
                    out.append(DigitalPort(cmd & 0x0F, lo | hi << 7))
                self._cmd, self._buf = None, bytearray()
        return out

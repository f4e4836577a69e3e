"""Feetech SCS/STS packet framing (the Dynamixel 1.0 layout), as pure functions on bytes.

Instruction: ``FF FF ID LEN INST P... CHK``; status reply: ``FF FF ID LEN ERR P... CHK``,
with ``LEN = len(P) + 2`` and ``CHK = ~(ID + LEN + INST|ERR + sum(P)) & 0xFF``.

References
----------
Feetech SMS/STS memory table and protocol manual; the official ``scservo_sdk``
(``feetech-servo-sdk`` on PyPI), against which the tests check every byte.
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
# The SDK never sends more than this; a longer length field is a corrupt frame.
MAX_PACKET_LEN = 250

INSTRUCTIONS = {
    "PING": 0x01,
    "READ": 0x02,
    "WRITE": 0x03,
    "REG_WRITE": 0x04,
    "ACTION": 0x05,
    "SYNC_READ": 0x82,
    "SYNC_WRITE": 0x83,
}
PING, READ, WRITE, REG_WRITE, ACTION, SYNC_READ, SYNC_WRITE = (
    INSTRUCTIONS[k]
    for k in ("PING", "READ", "WRITE", "REG_WRITE", "ACTION", "SYNC_READ", "SYNC_WRITE")
)

# Status error byte, bit -> meaning (STS manual, "status packet").
STATUS_ERROR_BITS = {
    0x01: "input voltage",
    0x02: "angle sensor",
    0x04: "overheat",
    0x08: "over current",
    0x20: "overload",
}


class ProtocolError(ValueError):
    """A byte sequence is not a valid Feetech packet; the message says what is wrong."""


class ChecksumError(ProtocolError):
    """A frame arrived whole but its checksum does not match."""


def checksum(body: bytes) -> int:
    """Checksum over ID, LEN, INST/ERR and parameters (everything after ``FF FF``)."""
    return ~sum(body) & 0xFF


def _check_byte(name: str, value: int, high: int = 0xFF) -> int:
    value = int(value)
    if not 0 <= value <= high:
        raise ValueError(f"{name} must be in [0, {high}], got {value}")
    return value


def encode_packet(servo_id: int, code: int, params: bytes | list[int] = b"") -> bytes:
    """Frame one packet: ``code`` is the instruction (host) or the error byte (servo).

    Parameters
    ----------
    servo_id : int
        0..253 (0xFE is broadcast).
    code : int
        Instruction or status error byte.
    params : bytes or list of int
        Parameter bytes, each 0..255.
    """
    try:
        params = bytes(params)
    except (ValueError, TypeError):
        raise ValueError(f"parameter bytes must be integers 0..255, got {list(params)}") from None
    _check_byte("servo_id", servo_id, BROADCAST_ID)
    body = bytes([servo_id, len(params) + 2, _check_byte("code", code)]) + params
    if len(body) + 3 > MAX_PACKET_LEN:
        raise ValueError(f"packet of {len(body) + 3} bytes exceeds {MAX_PACKET_LEN}")
    return HEADER + body + bytes([checksum(body)])


def ping_packet(servo_id: int) -> bytes:
    return encode_packet(servo_id, PING)


def read_packet(servo_id: int, address: int, length: int) -> bytes:
    return encode_packet(servo_id, READ, [address, length])


def write_packet(servo_id: int, address: int, data: bytes | list[int]) -> bytes:
    return encode_packet(servo_id, WRITE, [address, *data])


def sync_write_packet(address: int, length: int, data: dict[int, bytes]) -> bytes:
    """One broadcast write of ``length`` bytes at ``address`` to each ``{id: data}``."""
    params = bytearray((address, length))
    for servo_id, chunk in data.items():
        if len(chunk) != length:
            raise ValueError(f"sync-write data for id {servo_id} has {len(chunk)} bytes, "
                             f"expected {length}")
        params.append(servo_id)
        params += chunk
    return encode_packet(BROADCAST_ID, SYNC_WRITE, params)


def sync_read_packet(address: int, length: int, ids: list[int]) -> bytes:
    """Ask each servo in ``ids`` for ``length`` bytes at ``address``; each answers in turn."""
    return encode_packet(BROADCAST_ID, SYNC_READ, [address, length, *ids])


@dataclass(frozen=True)
class Packet:
    """A decoded frame. ``code`` is the instruction (host → servo) or error byte (reply)."""

    servo_id: int
    code: int
    params: bytes

    @property
    def errors(self) -> list[str]:
        """Names of the status error bits set (meaningful for replies only)."""
        return [name for bit, name in STATUS_ERROR_BITS.items() if self.code & bit]

    def to_dict(self) -> dict:
        return {"servo_id": self.servo_id, "code": self.code, "params": self.params.hex(),
                "errors": self.errors}


def decode_packet(frame: bytes) -> Packet:
    """Decode exactly one frame; raise :class:`ProtocolError` or :class:`ChecksumError`."""
    frame = bytes(frame)
    if len(frame) < 6 or frame[:2] != HEADER:
        raise ProtocolError(f"not a Feetech frame (need FF FF and >= 6 bytes): {frame.hex(' ')}")
    length = frame[3]
    if length < 2 or len(frame) != length + 4:
        raise ProtocolError(f"length field {length} does not match a {len(frame)}-byte frame")
    if checksum(frame[2:-1]) != frame[-1]:
        raise ChecksumError(f"checksum {frame[-1]:02x} != {checksum(frame[2:-1]):02x} "
                            f"in {frame.hex(' ')}")
    return Packet(frame[2], frame[4], frame[5:-1])


class PacketReader:
    """Incremental decoder: feed bytes, get whole packets; skips garbage to the next header.

    A frame whose checksum fails is reported (``bad_frames``) and its first header byte
    dropped, so a corrupt frame never swallows the good frame behind it; a header whose
    length runs past a complete, valid frame already received is skipped as noise.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.bad_frames: list[str] = []
        self.skipped_bytes = 0

    def clear(self) -> None:
        """Drop a partial frame (a new request makes any old reply stale)."""
        self._buf.clear()

    def feed(self, data: bytes) -> list[Packet]:
        self._buf += data
        out = []
        while True:
            start = self._buf.find(HEADER)
            if start < 0:
                # Keep a trailing FF: it may be the first half of the next header.
                keep = 1 if self._buf[-1:] == b"\xff" else 0
                self.skipped_bytes += len(self._buf) - keep
                del self._buf[: len(self._buf) - keep]
                return out
            self.skipped_bytes += start
            del self._buf[:start]
            if len(self._buf) < 4:
                return out
            # FF FF FF ...: the first FF is noise before the real header.
            if self._buf[2] == 0xFF:
                del self._buf[0]
                self.skipped_bytes += 1
                continue
            length = self._buf[3]
            if length < 2 or length + 4 > MAX_PACKET_LEN:
                del self._buf[0]
                self.skipped_bytes += 1
                continue
            if len(self._buf) < length + 4:
                # Wait for the rest, unless a whole valid frame already follows: then this
                # header was noise claiming a length, and waiting would hide that frame
                # (the bus is quiet after a reply, so the missing bytes never come).
                later = self._next_whole_frame()
                if later is None:
                    return out
                self.skipped_bytes += later
                del self._buf[:later]
                continue
            frame = bytes(self._buf[: length + 4])
            try:
                out.append(decode_packet(frame))
            except ProtocolError as exc:
                self.bad_frames.append(str(exc))
                del self._buf[0]
                self.skipped_bytes += 1
                continue
            del self._buf[: length + 4]

    def _next_whole_frame(self) -> int | None:
        """Offset (> 0) of the first header in the buffer that starts a complete frame
        with a valid checksum, or None."""
        at = self._buf.find(HEADER, 1)
        while at >= 0:
            if at + 4 <= len(self._buf):
                length = self._buf[at + 3]
                end = at + length + 4
                if 2 <= length and end <= len(self._buf) and self._buf[at + 2] != 0xFF:
                    if checksum(self._buf[at + 2 : end - 1]) == self._buf[end - 1]:
                        return at
            at = self._buf.find(HEADER, at + 1)
        return None

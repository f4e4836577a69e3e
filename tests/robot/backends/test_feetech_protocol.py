"""Feetech packets checked byte for byte against the official SDK (feetech-servo-sdk, imported
as ``scservo_sdk``) driven through a fake port, and our decoder against the emulator."""

from __future__ import annotations

import random

import pytest

from eyehand.robot.backends.feetech import protocol as P
from eyehand.robot.backends.feetech.emulator import FeetechEmulator
from eyehand.robot.backends.feetech.registers import (
    STS3215_CONTROL_TABLE,
    decode_value,
    encode_value,
)

scs = pytest.importorskip("scservo_sdk", reason="feetech-servo-sdk (the test extra) not installed")

N_RANDOM = 1000


class FakePort:
    """The SDK's PortHandler surface; written bytes are captured, replies come from
    ``respond(bytes) -> bytes`` (the emulator, or nothing)."""

    def __init__(self, respond=lambda data: b""):
        self.is_using = False
        self.written: list[bytes] = []
        self._respond = respond
        self._rx = bytearray()

    def clearPort(self):
        pass

    def writePort(self, packet):
        data = bytes(packet)
        self.written.append(data)
        self._rx += self._respond(data)
        return len(data)

    def readPort(self, length):
        out, self._rx[:] = bytes(self._rx[:length]), self._rx[length:]
        return out

    def setPacketTimeout(self, n):
        self._waits = 0

    def isPacketTimeout(self):
        # Everything the emulator says is already buffered: an empty buffer is a timeout.
        return not self._rx


@pytest.fixture()
def sdk():
    return scs.PacketHandler(0)  # 0: little-endian words, the STS series


def test_reference_packets_from_hardware_doc():
    # Captured from the official SDK (HARDWARE.md), independent of both implementations.
    assert P.write_packet(1, 42, encode_value("Goal_Position", 2048)).hex() == "ffff0105032a0008c4"
    assert P.ping_packet(1).hex() == "ffff010201fb"
    sw = {1: 2048, 2: 1024, 3: 3072, 4: 2000, 5: 100, 6: 4095}
    assert P.sync_write_packet(42, 2, {i: v.to_bytes(2, "little") for i, v in sw.items()}).hex() == (
        "fffffe16832a0201000802000403000c04d007056400" "06ff0fc6")
    assert P.sync_read_packet(56, 2, [1, 2, 3, 4, 5, 6]).hex() == "fffffe0a823802010203040506" "26"


def test_ping_bytes_match_sdk(sdk):
    rng = random.Random(1)
    for _ in range(N_RANDOM):
        servo_id = rng.randrange(0, scs.BROADCAST_ID)
        port = FakePort()
        sdk.ping(port, servo_id)
        assert port.written[0] == P.ping_packet(servo_id)


def test_read_bytes_match_sdk(sdk):
    rng = random.Random(2)
    for _ in range(N_RANDOM):
        servo_id, address = rng.randrange(0, scs.BROADCAST_ID), rng.randrange(256)
        length = rng.choice([1, 2, 4, rng.randrange(1, 64)])
        port = FakePort()
        sdk.readTxRx(port, servo_id, address, length)
        assert port.written == [P.read_packet(servo_id, address, length)]


def test_write_bytes_match_sdk(sdk):
    rng = random.Random(3)
    for _ in range(N_RANDOM):
        servo_id, address = rng.randrange(0, scs.BROADCAST_ID + 1), rng.randrange(256)
        data = [rng.randrange(256) for _ in range(rng.randrange(1, 40))]
        port = FakePort()
        sdk.writeTxOnly(port, servo_id, address, len(data), data)
        assert port.written == [P.write_packet(servo_id, address, data)]


def test_sync_write_bytes_match_sdk(sdk):
    rng = random.Random(4)
    for _ in range(N_RANDOM):
        address, length = rng.randrange(256), rng.choice([1, 2, 4])
        ids = rng.sample(range(scs.MAX_ID + 1), rng.randrange(1, 12))
        data = {i: bytes(rng.randrange(256) for _ in range(length)) for i in ids}
        port = FakePort()
        group = scs.GroupSyncWrite(port, sdk, address, length)
        for i in ids:
            assert group.addParam(i, list(data[i]))
        group.txPacket()
        assert port.written == [P.sync_write_packet(address, length, data)]


def test_sync_read_bytes_match_sdk(sdk):
    rng = random.Random(5)
    for _ in range(N_RANDOM):
        address, length = rng.randrange(256), rng.choice([1, 2, 4])
        ids = rng.sample(range(scs.MAX_ID + 1), rng.randrange(1, 12))
        port = FakePort()
        group = scs.GroupSyncRead(port, sdk, address, length)
        for i in ids:
            group.addParam(i)
        group.txPacket()
        assert port.written == [P.sync_read_packet(address, length, ids)]


def test_sdk_word_encoding_matches_register_codec():
    rng = random.Random(6)
    for _ in range(N_RANDOM):
        v = rng.randrange(1 << 16)
        assert encode_value("Goal_Position", v) == bytes([scs.SCS_LOBYTE(v), scs.SCS_HIBYTE(v)])
        s = rng.randrange(-(1 << 15) + 1, 1 << 15)
        # The SDK's sign-magnitude helpers (bit 15 for velocities).
        assert decode_value("Goal_Velocity", encode_value("Goal_Velocity", s)) == s
        assert int.from_bytes(encode_value("Goal_Velocity", s), "little") == scs.SCS_TOSCS(s, 15)


def test_sdk_reads_emulator_and_our_decoder_agrees(sdk):
    rng = random.Random(7)
    emu = FeetechEmulator(ids=range(1, 7), positions={i: rng.randrange(4096) for i in range(1, 7)})
    port = FakePort(emu.handle)
    for i in range(1, 7):
        model, result, error = sdk.ping(port, i)
        assert (model, result, error) == (777, scs.COMM_SUCCESS, 0)
    for _ in range(N_RANDOM):
        servo_id = rng.randrange(1, 7)
        name = rng.choice(list(STS3215_CONTROL_TABLE))
        address, size = STS3215_CONTROL_TABLE[name]
        data, result, error = sdk.readTxRx(port, servo_id, address, size)
        assert result == scs.COMM_SUCCESS and error == 0
        reply = emu.handle(P.read_packet(servo_id, address, size))
        pkt = P.decode_packet(reply)
        assert (pkt.servo_id, pkt.code, list(pkt.params)) == (servo_id, 0, data)
        # A single changed byte always changes the sum mod 256 (or the frame shape):
        k = rng.randrange(len(reply))
        corrupted = bytearray(reply)
        corrupted[k] ^= rng.randrange(1, 256)
        with pytest.raises(P.ProtocolError):
            P.decode_packet(bytes(corrupted))


def test_sdk_sync_write_moves_emulator_and_sync_read_returns_it(sdk):
    t = [0.0]
    emu = FeetechEmulator(ids=range(1, 7), clock=lambda: t[0])
    port = FakePort(emu.handle)
    for i in range(1, 7):
        sdk.write1ByteTxRx(port, i, 40, 1)  # Torque_Enable
    goals = {1: 100, 2: 4000, 3: 2048, 4: 3000, 5: 1000, 6: 2500}
    group = scs.GroupSyncWrite(port, sdk, 42, 2)
    for i, g in goals.items():
        group.addParam(i, [scs.SCS_LOBYTE(g), scs.SCS_HIBYTE(g)])
    group.txPacket()
    t[0] = 10.0  # long enough at 3000 ticks/s for any goal
    reader = scs.GroupSyncRead(port, sdk, 56, 2)
    for i in goals:
        reader.addParam(i)
    assert reader.txRxPacket() == scs.COMM_SUCCESS
    assert {i: reader.getData(i, 56, 2) for i in goals} == goals


def test_reader_resynchronises_on_garbage():
    rng = random.Random(8)
    frames = [P.encode_packet(rng.randrange(1, 0xFD), 0, bytes(rng.randrange(256) for _ in
                                                               range(rng.randrange(0, 6))))
              for _ in range(200)]
    stream = bytearray()
    for f in frames:
        # Garbage without FF keeps every garbage run from forming a false header.
        stream += bytes(rng.randrange(0, 0xFF) for _ in range(rng.randrange(0, 8))) + f
    reader = P.PacketReader()
    got = []
    for k in range(0, len(stream), 7):  # arbitrary chunking
        got += reader.feed(bytes(stream[k:k + 7]))
    assert [P.encode_packet(p.servo_id, p.code, p.params) for p in got] == frames


def test_status_error_bits_named():
    pkt = P.decode_packet(P.encode_packet(3, 0x24, b""))
    assert pkt.errors == ["overheat", "overload"]


def test_encode_rejects_bad_input():
    with pytest.raises(ValueError, match="servo_id"):
        P.ping_packet(300)
    with pytest.raises(ValueError, match="does not fit"):
        encode_value("Goal_Position", 70000)
    with pytest.raises(KeyError, match="no register"):
        encode_value("Goal_Pos", 1)

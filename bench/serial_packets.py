"""Feetech packet throughput: eyehand's encoder/decoder side by side with the official SDK
(feetech-servo-sdk, ``scservo_sdk``) on the same inputs, through an in-memory fake port.

    python bench/serial_packets.py [--n 20000]

Prints, per operation, the best-of-5 time per packet for both and the ratio (SDK / eyehand). At 1 Mbps
a 6-servo sync-write frame (26 bytes) takes 260 µs on the wire, so either encoder is far
from being the bottleneck; the numbers are here so nobody has to guess.
"""

from __future__ import annotations

import argparse
import random
import time

from eyehand.robot.backends.feetech import protocol as P


class _Port:
    """The SDK's PortHandler surface: written bytes kept, replies served from a buffer."""

    def __init__(self):
        self.is_using = False
        self.rx = bytearray()

    def clearPort(self):
        pass

    def writePort(self, packet):
        return len(packet)

    def readPort(self, n):
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def setPacketTimeout(self, n):
        pass

    def isPacketTimeout(self):
        return not self.rx


def _time(fn, n, repeat=5):
    """Best of ``repeat`` runs (the machine is shared), per packet."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    n = ap.parse_args(argv).n
    import scservo_sdk as scs

    rng = random.Random(0)
    goals = [{i: rng.randrange(4096) for i in range(1, 7)} for _ in range(n)]
    sdk, port = scs.PacketHandler(0), _Port()

    def ours_sync_write():
        for g in goals:
            P.sync_write_packet(42, 2, {i: v.to_bytes(2, "little") for i, v in g.items()})

    def sdk_sync_write():
        for g in goals:
            group = scs.GroupSyncWrite(port, sdk, 42, 2)
            for i, v in g.items():
                group.addParam(i, [scs.SCS_LOBYTE(v), scs.SCS_HIBYTE(v)])
            group.txPacket()

    replies = [P.encode_packet(rng.randrange(1, 7), 0, bytes([rng.randrange(256),
                                                             rng.randrange(16)])) for _ in range(n)]

    def ours_decode():
        reader = P.PacketReader()
        for r in replies:
            reader.feed(r)

    def sdk_decode():
        for r in replies:
            port.rx[:] = r
            sdk.rxPacket(port)

    print(f"{'operation':<28}{'eyehand µs':>12}{'scservo_sdk µs':>16}{'sdk/eyehand':>13}")
    for name, ours, theirs in [("sync-write 6 servos (encode)", ours_sync_write, sdk_sync_write),
                               ("status reply (decode)", ours_decode, sdk_decode)]:
        a, b = _time(ours, n) * 1e6, _time(theirs, n) * 1e6
        print(f"{name:<28}{a:>12.2f}{b:>16.2f}{b / a:>13.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

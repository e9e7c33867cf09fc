"""A stand-in VR app: sends VR samples to a UDPPoseEndpoint, and a CLI that streams a synthetic one.

    python -m pipeline.teleop.client --port 47000 --hz 90 --seconds 2 --pattern circle --bad 5

streams the clutch held and a small circle in the VR frame; `--bad N` interleaves N invalid
datagrams (malformed, out of range, out of order, in turn) so the endpoint's counters can be checked.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import time
from collections import Counter
from collections.abc import Sequence
from types import TracebackType
from typing import Self

import numpy as np

from pipeline.teleop.endpoint import MAX_DATAGRAM_BYTES, WIRE_VERSION, encode
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, VRSample

# Where the synthetic controller is held: OpenXR's stage frame is y up, -z forward, so this is
# chest height, 30 cm in front. Only relative motion reaches the robot, so the choice is cosmetic.
CENTER_M = np.array([0.0, 1.2, -0.3])
CIRCLE_RADIUS_M = 0.05
CIRCLE_PERIOD_S = 2.0
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])

# The invalid datagrams --bad sends, in turn, and the endpoint counter each one should raise. The first
# three cover the three counters, so even --bad 3 checks them all.
BAD_KINDS: tuple[tuple[str, str], ...] = (
    ("bad_json", "malformed"),
    ("far_position", "out_of_range"),
    ("duplicate_seq", "out_of_order"),
    ("missing_key", "malformed"),
    ("nan", "out_of_range"),
    ("wrong_version", "malformed"),
    ("non_unit_quaternion", "out_of_range"),
    ("oversize", "malformed"),
)


class PoseClient:
    """Sends VR samples (one datagram each) to the endpoint at `host`:`port`."""

    def __init__(self, host: str, port: int) -> None:
        self.address = (host, int(port))
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, sample: VRSample) -> int:
        """Send `sample` (pose (7,), hand (n_hand,) or None); returns the datagram's size in bytes."""
        return self.send_raw(encode(sample))

    def send_raw(self, data: bytes) -> int:
        """Send `data` as is (for testing the endpoint's validation); returns bytes sent."""
        return self._sock.sendto(data, self.address)

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def synthetic_sample(seq: int, t: float, pattern: str = "circle", n_hand: int = 0) -> VRSample:
    """The synthetic operator at sender time `t`: clutch held, pose (7,) on a horizontal circle of
    CIRCLE_RADIUS_M around CENTER_M ("circle") or at it ("still"); hand (n_hand,) closing and opening
    slowly (0..0.5 rad) when n_hand > 0."""
    position = CENTER_M.copy()
    if pattern == "circle":
        phase = 2.0 * math.pi * t / CIRCLE_PERIOD_S
        position += CIRCLE_RADIUS_M * np.array([math.cos(phase) - 1.0, 0.0, math.sin(phase)])  # starts at CENTER_M
    elif pattern != "still":
        raise ValueError(f"pattern must be 'circle' or 'still', got {pattern!r}")
    hand = np.full(n_hand, 0.25 * (1.0 - math.cos(2.0 * math.pi * t / 4.0))) if n_hand > 0 else None
    pose = np.concatenate([position, IDENTITY_QUAT])
    return VRSample(t=t, seq=seq, pose=pose, buttons=Buttons(engage=True), hand=hand)


def bad_datagram(kind: str, last: VRSample) -> bytes:
    """An invalid datagram of `kind` (a BAD_KINDS name), built from `last`, the last valid sample sent."""
    msg = json.loads(encode(last))
    if kind == "bad_json":
        return b'{"v": 1, "seq": ' + str(last.seq).encode() + b', "pose": [0, 0'  # cut off mid-datagram
    if kind == "duplicate_seq":
        return encode(last)  # a duplicated datagram: seq equal to one already accepted
    if kind == "far_position":
        msg["pose"][0] = 30.0  # centimetres sent as metres, say
    elif kind == "missing_key":
        del msg["buttons"]
    elif kind == "nan":
        msg["pose"][1] = math.nan  # Python writes NaN; JSON has no NaN, the endpoint rejects it anyway
    elif kind == "wrong_version":
        msg["v"] = WIRE_VERSION + 1
    elif kind == "non_unit_quaternion":
        msg["pose"][3:] = [0.5, 0.0, 0.0, 0.0]
    elif kind == "oversize":
        msg["pad"] = "x" * MAX_DATAGRAM_BYTES
    else:
        raise ValueError(f"unknown bad datagram kind {kind!r}; known: {[k for k, _ in BAD_KINDS]}")
    return json.dumps(msg).encode("utf-8")


def stream(
    client: PoseClient, hz: float, seconds: float, pattern: str = "circle", bad: int = 0, n_hand: int = 0
) -> dict[str, int]:
    """Send round(hz * seconds) synthetic samples at `hz` (paced on the sender's clock, no drift) with
    `bad` invalid datagrams spread evenly among them. Returns what was sent: samples, bad, and the
    endpoint counter each bad datagram should raise (malformed, out_of_range, out_of_order)."""
    n = max(1, round(hz * seconds))  # at least one valid sample, so a duplicate has something to repeat
    # Bad datagram i goes right after valid sample after[i]: evenly spread, never before the first.
    after = [(i + 1) * n // (bad + 1) for i in range(bad)]
    sent: Counter[str] = Counter()
    t0 = time.perf_counter()
    b = 0
    for i in range(n):
        delay = t0 + i / hz - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        sample = synthetic_sample(i, time.perf_counter() - t0, pattern, n_hand)
        client.send(sample)
        sent["samples"] += 1
        while b < bad and after[b] == i:
            kind, counter = BAD_KINDS[b % len(BAD_KINDS)]
            client.send_raw(bad_datagram(kind, sample))
            sent["bad"] += 1
            sent[counter] += 1
            b += 1
    return {k: sent[k] for k in ("samples", "bad", "malformed", "out_of_range", "out_of_order")}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pipeline.teleop.client",
        description="Stream synthetic VR controller samples (clutch held) to a teleop UDP endpoint.",
    )
    parser.add_argument("--host", default="127.0.0.1", help="endpoint host (default: %(default)s)")
    parser.add_argument("--port", type=int, required=True, help="endpoint UDP port")
    parser.add_argument("--hz", type=float, default=VR_RATE_HZ, help="send rate, Hz (default: %(default)s)")
    parser.add_argument("--seconds", type=float, default=2.0, help="how long to stream, s (default: %(default)s)")
    parser.add_argument(
        "--pattern", choices=("circle", "still"), default="circle",
        help="controller motion: a 5 cm horizontal circle every 2 s, or held still (default: %(default)s)",
    )
    parser.add_argument(
        "--bad", type=int, default=0, metavar="N",
        help="also send N invalid datagrams interleaved: malformed, out of range, out of order in turn (default: 0)",
    )
    parser.add_argument(
        "--hand", type=int, default=0, metavar="N_HAND",
        help="include N_HAND finger joint targets per sample, for full teleoperation (default: 0, none)",
    )
    args = parser.parse_args(argv)
    if not args.hz > 0 or not args.seconds > 0 or args.bad < 0 or args.hand < 0:
        parser.error("--hz and --seconds must be > 0; --bad and --hand must be >= 0")
    with PoseClient(args.host, args.port) as client:
        t0 = time.perf_counter()
        sent = stream(client, args.hz, args.seconds, args.pattern, args.bad, args.hand)
        elapsed = time.perf_counter() - t0
    print(
        f"sent {sent['samples']} samples and {sent['bad']} bad datagrams (malformed={sent['malformed']} "
        f"out_of_range={sent['out_of_range']} out_of_order={sent['out_of_order']}) to {args.host}:{args.port} "
        f"in {elapsed:.2f} s ({(sent['samples'] - 1) / max(elapsed, 1e-9):.1f} Hz)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

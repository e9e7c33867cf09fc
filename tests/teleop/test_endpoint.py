"""The live UDP operator endpoint: wire format, validation counters, the stale-stream watchdog, a real client."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.teleop.client import BAD_KINDS, PoseClient, bad_datagram, synthetic_sample
from pipeline.teleop.endpoint import (
    MAX_DATAGRAM_BYTES,
    MessageError,
    UDPPoseEndpoint,
    decode,
    encode,
)
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, OperatorInput, VRSample

REPO = Path(__file__).resolve().parents[2]
POSE = np.array([0.1, 1.2, -0.3, 1.0, 0.0, 0.0, 0.0])


class FakeClock:
    """A settable time source: the watchdog tests never depend on the machine's scheduling."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def sample(seq: int, pose: np.ndarray = POSE, hand: np.ndarray | None = None) -> VRSample:
    return VRSample(t=0.01 * seq, seq=seq, pose=pose, buttons=Buttons(engage=True), hand=hand)


def datagram(**changes: object) -> bytes:
    msg = json.loads(encode(sample(1)))
    for k, v in changes.items():
        if v is ...:
            del msg[k]
        else:
            msg[k] = v
    return json.dumps(msg).encode()


def wait_for(ep: UDPPoseEndpoint, key: str, value: int, timeout_s: float = 2.0) -> dict[str, int]:
    deadline = time.monotonic() + timeout_s
    while (s := ep.stats())[key] < value and time.monotonic() < deadline:
        time.sleep(0.005)
    return s


def test_encode_decode_round_trip() -> None:
    q = np.array([0.9, 0.1, -0.3, 0.2])
    pose = np.concatenate([[0.5, -1.0, 2.9], q / np.linalg.norm(q)])
    hand = np.linspace(-1.0, 1.5, 12)
    s = VRSample(t=12.345678, seq=42, pose=pose, buttons=Buttons(engage=True, release=True), hand=hand)
    back = decode(encode(s), n_hand=12)
    assert (back.t, back.seq, back.buttons) == (s.t, s.seq, s.buttons)
    np.testing.assert_allclose(back.pose, pose, rtol=0, atol=1e-15)
    np.testing.assert_allclose(back.hand, hand, rtol=0, atol=0)
    assert back.pose.shape == (7,) and back.hand.shape == (12,)
    assert not back.pose.flags.writeable  # shared between ticks: nobody edits it in place
    handheld = decode(encode(sample(3)), n_hand=None)
    assert handheld.hand is None and handheld.buttons == Buttons(engage=True)
    assert len(encode(s)) < MAX_DATAGRAM_BYTES // 8


@pytest.mark.parametrize("pattern", ["circle", "still"])
def test_synthetic_samples_are_valid(pattern: str) -> None:
    poses = [decode(encode(synthetic_sample(i, i / 90, pattern, n_hand=12)), n_hand=12).pose for i in range(180)]
    spread = np.ptp(np.array(poses)[:, :3], axis=0)
    assert spread.max() == (pytest.approx(0.10, abs=0.01) if pattern == "circle" else 0.0)  # a 5 cm radius


def test_quaternion_near_unit_is_normalised() -> None:
    pose = POSE.copy()
    pose[3:] = [1.03, 0.0, 0.0, 0.0]
    back = decode(encode(sample(1, pose)))
    assert np.linalg.norm(back.pose[3:]) == pytest.approx(1.0, abs=1e-12)


def test_encode_refuses_non_finite() -> None:
    pose = POSE.copy()
    pose[0] = math.nan
    with pytest.raises(MessageError) as e:
        encode(sample(1, pose))
    assert e.value.reason == "out_of_range"


BAD = {
    "not json": (b'{"v": 1, "seq": ', "malformed"),
    "not utf-8": (b"\xff\xfe{}", "malformed"),
    "not an object": (b"[1, 2, 3]", "malformed"),
    "deep nesting": (b"[" * 5000, "malformed"),
    "missing key": (datagram(buttons=...), "malformed"),
    "extra key": (datagram(extra=1), "malformed"),
    "wrong version": (datagram(v=2), "malformed"),
    "version as float": (datagram(v=1.0), "malformed"),
    "seq as float": (datagram(seq=3.0), "malformed"),
    "seq as bool": (datagram(seq=True), "malformed"),
    "pose too short": (datagram(pose=[0, 0, 0, 1, 0, 0]), "malformed"),
    "pose with a string": (datagram(pose=[0, 0, "0", 1, 0, 0, 0]), "malformed"),
    "button not bool": (datagram(buttons={"engage": 1, "release": False}), "malformed"),
    "button missing": (datagram(buttons={"engage": True}), "malformed"),
    "duplicate key": (b'{"v":1,"v":1,"seq":1,"t":0,"pose":[0,0,0,1,0,0,0],"buttons":{"engage":true,"release":false}}',
                      "malformed"),
    "oversize": (datagram(pad="x" * MAX_DATAGRAM_BYTES), "malformed"),
    "nan": (datagram(pose=[0, math.nan, 0, 1, 0, 0, 0]), "out_of_range"),
    "inf t": (datagram(t=math.inf), "out_of_range"),
    "1e999": (datagram(t=1.0).replace(b'"t": 1.0', b'"t": 1e999'), "out_of_range"),
    "huge int": (datagram(pose=[10**400, 0, 0, 1, 0, 0, 0]), "out_of_range"),
    "negative seq": (datagram(seq=-1), "out_of_range"),
    "far position": (datagram(pose=[0, 0, 3.2, 1, 0, 0, 0]), "out_of_range"),
    "non-unit quaternion": (datagram(pose=[0, 0, 0, 0.9, 0, 0, 0.1]), "out_of_range"),
    "zero quaternion": (datagram(pose=[0, 0, 0, 0, 0, 0, 0]), "out_of_range"),
    "hand beyond 2 pi": (datagram(hand=[7.0] + [0.0] * 11), "out_of_range"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_decode_rejects(name: str) -> None:
    data, reason = BAD[name]
    with pytest.raises(MessageError) as e:
        decode(data, n_hand=12 if "hand" in name else None)
    assert e.value.reason == reason


def test_hand_length_and_presence() -> None:
    hand = np.zeros(12)
    assert decode(encode(sample(1, hand=hand)), n_hand=12).hand.shape == (12,)
    for data in (encode(sample(1, hand=np.zeros(11))), encode(sample(1))):  # wrong length; absent in full teleop
        with pytest.raises(MessageError) as e:
            decode(data, n_hand=12)
        assert e.value.reason == "malformed"


def test_each_rejection_counted_and_endpoint_keeps_working() -> None:
    clock = FakeClock()
    ep = UDPPoseEndpoint(n_hand=12, clock=clock)  # not started: handle() is what the receive loop calls
    try:
        hand = np.zeros(12)
        assert ep.handle(encode(sample(5, hand=hand)))
        rejected = {
            b"{not json": "malformed",
            datagram(buttons=...): "malformed",
            datagram(v=7): "malformed",
            encode(sample(6, hand=np.zeros(3))): "malformed",
            datagram(pose=[0, math.nan, 0, 1, 0, 0, 0], hand=[0.0] * 12): "out_of_range",
            datagram(pose=[4.0, 0, 0, 1, 0, 0, 0], hand=[0.0] * 12): "out_of_range",
            datagram(pose=[0, 0, 0, 2.0, 0, 0, 0], hand=[0.0] * 12): "out_of_range",
            encode(sample(5, hand=hand)): "out_of_order",  # duplicate
            encode(sample(4, hand=hand)): "out_of_order",  # late
        }
        for data, reason in rejected.items():
            before = ep.stats()[reason]
            assert not ep.handle(data)
            assert ep.stats()[reason] == before + 1, reason
        assert ep.read().seq == 5  # the rejected ones changed nothing
        assert ep.handle(encode(sample(6, hand=hand)))
        assert ep.read().seq == 6
        assert ep.stats() == {"received": 11, "accepted": 2, "malformed": 4, "out_of_order": 2, "out_of_range": 3,
                              "stale_events": 0}
    finally:
        ep.close()


def test_receive_loop_survives_bad_datagrams() -> None:
    with UDPPoseEndpoint() as ep, PoseClient(*ep.address) as client:
        last = sample(1)
        client.send(last)
        assert ep.wait_next(2.0).seq == 1
        for kind, _ in BAD_KINDS:
            client.send_raw(bad_datagram(kind, last))
        client.send_raw(b"")  # an empty datagram is legal UDP
        client.send(sample(2))
        got = ep.wait_next(2.0)
        assert got is not None and got.seq == 2
        assert isinstance(ep.last_received_at, float) and ep.last_received_at <= time.perf_counter()
        s = wait_for(ep, "received", len(BAD_KINDS) + 3)
        assert s == {"received": len(BAD_KINDS) + 3, "accepted": 2, "malformed": 5, "out_of_order": 1,
                     "out_of_range": 3, "stale_events": 0}


def test_watchdog_stale_and_fresh_again() -> None:
    clock = FakeClock()
    ep = UDPPoseEndpoint(clock=clock)
    try:
        source: OperatorInput = ep  # what the teleop loop holds (the Protocol is not runtime-checkable)
        assert source.rate_hz == VR_RATE_HZ
        assert ep.read() is None and ep.stale and ep.age_s() == math.inf  # nothing yet: stale, no event
        ep.handle(encode(sample(1)))
        clock.t += 0.100  # exactly stale_s: still fresh
        assert ep.read().seq == 1 and not ep.stale and ep.age_s() == pytest.approx(0.100)
        clock.t += 0.001
        assert ep.stale and ep.read() is None
        assert ep.read() is None and ep.stats()["stale_events"] == 1  # one transition, however often polled
        ep.handle(encode(sample(2)))
        assert not ep.stale and ep.read().seq == 2
        # Goes stale with nobody polling, then a sample arrives: the transition still counts, once.
        clock.t += 0.5
        ep.handle(encode(sample(3)))
        assert ep.read().seq == 3 and ep.stats()["stale_events"] == 2
        clock.t += 0.05  # 90 Hz jitter is not staleness
        ep.handle(encode(sample(4)))
        clock.t += 0.05
        assert ep.read().seq == 4 and ep.stats()["stale_events"] == 2
    finally:
        ep.close()


def test_watchdog_real_time() -> None:
    with UDPPoseEndpoint(stale_s=0.2) as ep, PoseClient(*ep.address) as client:  # slack for a loaded CI box
        client.send(sample(1))
        assert ep.wait_next(2.0) is not None and ep.read() is not None
        time.sleep(0.3)
        assert ep.read() is None and ep.stale and ep.stats()["stale_events"] == 1


def test_restarted_sender_resyncs_after_silence() -> None:
    clock = FakeClock()
    ep = UDPPoseEndpoint(clock=clock, resync_after_s=1.0)
    try:
        ep.handle(encode(sample(500)))
        clock.t += 0.5
        assert not ep.handle(encode(sample(0)))  # a late datagram, not a new stream
        clock.t += 0.6  # 1.1 s since the last accepted one: the VR app was restarted
        assert ep.handle(encode(sample(0))) and ep.read().seq == 0
        assert ep.stats()["out_of_order"] == 1
    finally:
        ep.close()
    strict = UDPPoseEndpoint(clock=clock, resync_after_s=None)
    try:
        strict.handle(encode(sample(500)))
        clock.t += 100.0
        assert not strict.handle(encode(sample(0)))
    finally:
        strict.close()


def test_wait_next_times_out_and_close_is_idempotent() -> None:
    ep = UDPPoseEndpoint().start()
    t0 = time.monotonic()
    assert ep.wait_next(0.05) is None
    assert 0.04 < time.monotonic() - t0 < 1.0
    ep.close()
    ep.close()
    assert ep.wait_next(1.0) is None  # closed: returns at once


def test_real_client_process() -> None:
    with UDPPoseEndpoint() as ep:
        port = ep.address[1]
        proc = subprocess.run(
            [sys.executable, "-m", "pipeline.teleop.client", "--port", str(port), "--hz", "90", "--seconds", "1",
             "--bad", "5"],
            check=False, cwd=REPO, capture_output=True, text=True, timeout=15,
        )
        assert proc.returncode == 0, proc.stderr
        summary = proc.stdout.strip().splitlines()[-1]
        assert re.match(r"sent 90 samples and 5 bad datagrams \(malformed=2 out_of_range=2 out_of_order=1\)", summary)
        s = wait_for(ep, "received", 95)
        assert s["received"] == 95, s
        assert s["accepted"] >= 80, s
        assert (s["malformed"], s["out_of_range"], s["out_of_order"]) == (2, 2, 1), s
        got = ep.read()  # the stream just ended: the last sample is still fresh, or the watchdog held
        assert got is None or (got.seq == 89 and got.buttons.engage)
        with PoseClient(*ep.address) as client:  # the receive loop is still serving
            client.send(sample(1000))
            assert ep.wait_next(2.0).seq == 1000

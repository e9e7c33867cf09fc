"""Session logs: MCAP with Foxglove schemas, quaternion order, exact VR round trip, replay, metadata, misuse."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pipeline.sessionlog.format import pose_from_message, pose_message
from pipeline.sessionlog.reader import read_vr_samples, session_metadata
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sessionlog.replay import ReplayInput
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, VRSample

ARM = tuple(f"a{i}" for i in range(6))
HAND = tuple(f"h{i}" for i in range(12))
FINGERS = ("thumb", "index", "middle", "ring", "little")


def obs(t: float, cameras: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    gen = np.random.default_rng(int(t * 1000))
    out = {
        "arm_qpos": gen.normal(size=6).astype(np.float32), "hand_qpos": gen.normal(size=12).astype(np.float32),
        "hand_effort": gen.normal(size=12).astype(np.float32), "hand_target": np.zeros(12, np.float32),
        "ee_pose": np.array([0.1, 0.2, 0.3, 0.5, -0.5, 0.5, -0.5], np.float32),
        "object_pose": np.array([0.0, 0.0, 0.05, 1.0, 0.0, 0.0, 0.0], np.float32),
        "tactile_raw": np.zeros((5, 10, 12, 3), np.float32), "tactile_force": np.zeros((5, 3), np.float32),
        "tactile_slip": np.zeros(5, np.float32),
    }  # fmt: skip
    for cam in cameras:
        out[f"image_{cam}"] = gen.integers(0, 256, (8, 10, 3), dtype=np.uint8)
    return out


def samples(n: int, stale_every: int = 4) -> list[VRSample | None]:
    gen = np.random.default_rng(0)
    out: list[VRSample | None] = []
    for i in range(n):
        q = gen.normal(size=4)
        pose = np.concatenate([gen.normal(size=3), q / np.linalg.norm(q)])
        hand = gen.normal(size=12) if i % 3 == 0 else None
        out.append(None if i % stale_every == stale_every - 1 else VRSample(
            t=50.0 + i / VR_RATE_HZ, seq=i, pose=pose, buttons=Buttons(engage=i % 2 == 0, release=i == 5), hand=hand,
        ))  # fmt: skip
    return out


def record(path: Path, vr: list[VRSample | None], cameras: tuple[str, ...] = ("wrist",)) -> None:
    meta = {"task": "pick", "operator": {"name": "sim", "gain": np.float32(0.5)}}
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=cameras, metadata=meta)
    with SessionRecorder(path, **kw) as rec:  # type: ignore[arg-type]
        for i, s in enumerate(vr):
            t = i / VR_RATE_HZ
            rec.vr_sample(t, s)
            rec.arm_command(t, np.full(6, t), None if s is None else s.pose, s is not None)
            if i % 3 == 0:
                rec.tick(t, obs(t, cameras), np.zeros(6), np.zeros(12), 4, 3, i > 6)
        rec.close({"success": True, "anchors": 2, "weird": object()})


def test_log_opens_in_mcap_reader_with_foxglove_schemas(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    record(path, samples(12))
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        topics = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
        assert topics["/vr/pose"].name == "foxglove.PoseInFrame" and topics["/ee/pose"].name == "foxglove.PoseInFrame"
        assert topics["/arm/target_pose"].name == topics["/object/pose"].name == "foxglove.PoseInFrame"
        assert topics["/camera/wrist"].name == "foxglove.CompressedImage"
        assert topics["/tactile/raw"].name == "dexcopilot.Tensor" and topics["/labels"].name == "dexcopilot.Labels"
        assert all(sc.encoding == "jsonschema" and json.loads(sc.data)["title"] == sc.name for sc in topics.values())
        assert all(ch.message_encoding == "json" for ch in summary.channels.values())
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert counts["/vr/status"] == 12 and counts["/vr/pose"] == 9 and counts["/labels"] == 4
        assert counts["/arm/command"] == 12 and counts["/arm/target_pose"] == 9 and "/camera/top" not in topics
        for _, ch, msg in reader.iter_messages(topics=["/vr/pose", "/camera/wrist", "/labels"]):
            body = json.loads(msg.data)
            assert msg.log_time == msg.publish_time == body["timestamp"]["sec"] * 10**9 + body["timestamp"]["nsec"]
            if ch.topic == "/camera/wrist":
                assert body["format"] == "png" and body["frame_id"] == "wrist"
            if ch.topic == "/vr/pose":
                assert body["frame_id"] == "vr" and set(body["pose"]["orientation"]) == {"x", "y", "z", "w"}


def test_quaternion_order_round_trips_through_foxglove_xyzw() -> None:
    pose = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.4])  # ours: x, y, z, qw, qx, qy, qz
    msg = pose_message(1_500_000_000, "world", pose)
    assert msg["pose"]["orientation"] == {"x": 0.2, "y": 0.3, "z": 0.4, "w": 0.1}
    assert msg["pose"]["position"] == {"x": 1.0, "y": 2.0, "z": 3.0}
    assert msg["timestamp"] == {"sec": 1, "nsec": 500_000_000} and msg["frame_id"] == "world"
    assert np.array_equal(pose_from_message(json.loads(json.dumps(msg))), pose)


def test_vr_samples_come_back_exactly_in_order(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    vr = samples(20)
    record(path, vr, cameras=())
    got = read_vr_samples(path)
    assert [t for t, _ in got] == pytest.approx([i / VR_RATE_HZ for i in range(20)], abs=1e-9)
    for (_, a), b in zip(got, vr, strict=True):
        if b is None:
            assert a is None
            continue
        assert a is not None and (a.t, a.seq, a.buttons) == (b.t, b.seq, b.buttons)
        assert np.array_equal(a.pose, b.pose)  # w, x, y, z order survives Foxglove's x, y, z, w
        assert (a.hand is None) == (b.hand is None) and (a.hand is None or np.array_equal(a.hand, b.hand))


def test_replay_returns_the_recording_then_holds(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    vr = samples(10, stale_every=10)  # the last recorded tick is stale
    record(path, vr, cameras=())
    replay = ReplayInput(path)
    assert replay.rate_hz == VR_RATE_HZ and not replay.done
    for want in vr:
        got = replay.read()
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            assert got.seq == want.seq and got.buttons == want.buttons and np.array_equal(got.pose, want.pose)
    assert replay.done
    last = vr[-2]
    assert last is not None
    held = [replay.read() for _ in range(3)]
    for k, h in enumerate(held, start=1):
        assert h is not None and h.buttons == Buttons(engage=False, release=False)
        assert np.array_equal(h.pose, last.pose) and h.seq == last.seq + k and h.t > last.t
        assert (h.hand is None) == (last.hand is None)


def test_metadata_records(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    record(path, samples(9))
    meta = session_metadata(path)
    assert meta["session"]["task"] == "pick" and meta["session"]["operator"] == {"gain": 0.5, "name": "sim"}
    assert meta["session"]["log.cameras"] == ["wrist"] and meta["session"]["log.vr_rate_hz"] == VR_RATE_HZ
    s = meta["summary"]
    assert s["success"] is True and s["anchors"] == 2 and s["weird"].startswith("<object object")
    assert (s["log.n_ticks"], s["log.n_vr_ticks"], s["log.n_stale"]) == (3, 9, 2)
    assert s["log.duration_s"] == pytest.approx(6 / VR_RATE_HZ, abs=1e-9)


def test_an_exception_still_leaves_a_readable_log(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    with pytest.raises(RuntimeError, match="operator fell over"):
        with SessionRecorder(path, arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=(), metadata={}) as rec:
            rec.vr_sample(0.0, samples(1)[0])
            raise RuntimeError("operator fell over")
    assert session_metadata(path)["summary"]["log.error"] == "RuntimeError: operator fell over"
    assert len(read_vr_samples(path)) == 1


def test_misuse_is_refused(tmp_path: Path) -> None:
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=("wrist",))
    with pytest.raises(ValueError, match="'log.' prefix"):
        SessionRecorder(tmp_path / "a.mcap", metadata={"log.format": 2}, **kw)
    with pytest.raises(TypeError, match="not JSON serialisable"):
        SessionRecorder(tmp_path / "b.mcap", metadata={"when": object()}, **kw)
    assert not (tmp_path / "b.mcap").exists()
    with SessionRecorder(tmp_path / "c.mcap", metadata={}, **kw) as rec:
        with pytest.raises(ValueError, match="image_wrist"):
            rec.tick(0.0, obs(0.0), np.zeros(6), np.zeros(12), 4, 3, False)  # rendering was off
        with pytest.raises(ValueError, match="expected 6 values"):
            rec.arm_command(0.0, np.zeros(7), None, False)
        rec.vr_sample(1.0, None)
        with pytest.raises(ValueError, match="went back"):
            rec.vr_sample(0.5, None)
    with pytest.raises(ValueError, match="closed"):
        rec.vr_sample(2.0, None)
    with open(tmp_path / "c.mcap", "rb") as f:  # the refused tick wrote nothing, not even its joint states
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts.get("/arm/joint_states", 0) == 0 and counts.get("/arm/command", 0) == 0 and counts["/vr/status"] == 1
    assert session_metadata(tmp_path / "c.mcap")["summary"]["log.n_ticks"] == 0


def test_every_message_validates_against_its_channel_schema(tmp_path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema")  # a transitive dependency, not a declared one
    path = tmp_path / "s.mcap"
    record(path, samples(12))
    with open(path, "rb") as f:
        reader = make_reader(f)
        validators: dict[int, object] = {}
        n = 0
        for schema, ch, msg in reader.iter_messages():
            assert schema is not None
            if ch.id not in validators:
                spec = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(spec)
                validators[ch.id] = jsonschema.Draft202012Validator(spec)
            validators[ch.id].validate(json.loads(msg.data))  # type: ignore[attr-defined]
            n += 1
    assert n > 90 and len(validators) == 16  # every channel of a session with one camera

"""Session logs: MCAP with Foxglove's protobuf schemas, quaternion order, exact VR round trip, replay,
metadata, misuse, and every message valid against the schema the log carries."""

from __future__ import annotations

import builtins
import math
import signal
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader

from pipeline.sessionlog import recorder
from pipeline.sessionlog.format import epoch_ns, pose_from_message, pose_message
from pipeline.sessionlog.reader import read_vr_samples, session_metadata
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sessionlog.replay import ReplayInput
from pipeline.sessionlog.schemas import message_class
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, VRSample

ARM = tuple(f"a{i}" for i in range(6))
HAND = tuple(f"h{i}" for i in range(12))
FINGERS = ("thumb", "index", "middle", "ring", "little")


def obs(t: float, cameras: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    gen = np.random.default_rng(int(t * 1000))
    out = {
        "arm_qpos": gen.normal(size=6).astype(np.float32), "hand_qpos": gen.normal(size=12).astype(np.float32),
        "hand_effort": gen.normal(size=12).astype(np.float32), "hand_target": np.zeros(12, np.float32),
        "ee_pose": np.array([0.1, 0.2, 0.3, 0.5, -0.5, 0.5, -0.5], np.float32), "ee_command": np.array([0.11, 0.2, 0.3, 0.5, -0.5, 0.5, -0.5], np.float32),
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


EPOCH = "2025-11-01T00:00:00Z"


def record(path: Path, vr: list[VRSample | None], cameras: tuple[str, ...] = ("wrist",)) -> None:
    meta = {"task": "pick", "operator": {"name": "sim", "gain": np.float32(0.5)}}
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=cameras, metadata=meta, epoch=EPOCH)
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
        assert topics["/camera/wrist"].name == "foxglove.CompressedVideo"
        assert topics["/arm/joint_states"].name == topics["/hand/joint_states"].name == "foxglove.JointStates"
        assert topics["/tactile/raw"].name == "dexcopilot.Tensor" and topics["/labels"].name == "dexcopilot.Labels"
        for sc in topics.values():  # each schema record is a FileDescriptorSet that defines the message it names
            files = descriptor_pb2.FileDescriptorSet.FromString(sc.data).file
            assert sc.encoding == "protobuf" and any(f"{f.package}.{m.name}" == sc.name for f in files for m in f.message_type)
        assert all(ch.message_encoding == "protobuf" for ch in summary.channels.values())
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert counts["/vr/input"] == 12 and counts["/vr/pose"] == 9 and counts["/labels"] == 4  # input: every VR tick
        assert counts["/arm/command"] == 12 and counts["/arm/target_pose"] == 9 and "/camera/top" not in topics
        for sc, ch, msg in reader.iter_messages(topics=["/vr/pose", "/camera/wrist", "/labels"]):
            body = message_class(sc.name, sc.data).FromString(msg.data)
            assert msg.log_time == msg.publish_time == body.timestamp.seconds * 10**9 + body.timestamp.nanos
            assert msg.log_time >= epoch_ns(EPOCH)  # the epoch plus session time
            if ch.topic == "/camera/wrist":
                assert body.format == "h264" and body.frame_id == "wrist" and body.data[:4] == b"\x00\x00\x00\x01"  # Annex B
            if ch.topic == "/vr/pose":
                assert body.frame_id == "vr" and body.pose.orientation.w != 0


def test_quaternion_order_round_trips_through_foxglove_xyzw() -> None:
    pose = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.4])  # ours: x, y, z, qw, qx, qy, qz
    msg = pose_message(1_500_000_000, "world", pose)
    o, p = msg.pose.orientation, msg.pose.position
    assert (o.x, o.y, o.z, o.w) == (0.2, 0.3, 0.4, 0.1) and (p.x, p.y, p.z) == (1.0, 2.0, 3.0)
    assert (msg.timestamp.seconds, msg.timestamp.nanos) == (1, 500_000_000) and msg.frame_id == "world"
    assert np.array_equal(pose_from_message(type(msg).FromString(msg.SerializeToString())), pose)


def test_poses_encode_as_foxglove_sdk_does_and_keep_negative_zero() -> None:
    messages = pytest.importorskip("foxglove.messages")
    pose = np.array([1.0, -2.5, 3.0, 0.9, 0.1, -0.2, 0.3])
    ours = pose_message(1_761_955_200_123_456_789, "world", pose).SerializeToString()
    sdk = messages.PoseInFrame(
        timestamp=messages.Timestamp(1_761_955_200, 123_456_789), frame_id="world",
        pose=messages.Pose(position=messages.Vector3(x=1.0, y=-2.5, z=3.0), orientation=messages.Quaternion(x=0.1, y=-0.2, z=0.3, w=0.9)),
    ).encode()  # fmt: skip
    assert ours == sdk  # the same bytes as the official SDK
    signed = pose_message(0, "world", np.array([-0.0, 0.0, 1.0, 1.0, -0.0, 0.0, 0.0]))
    back = pose_from_message(type(signed).FromString(signed.SerializeToString()))
    assert [math.copysign(1, v) for v in back[[0, 4]]] == [-1, -1]  # the SDK's encode() would drop these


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
    assert meta["session"]["log.format"] == 3 and meta["session"]["log.epoch"] == EPOCH and meta["session"]["log.image_codec"] == "h264"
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


class InterruptingFile:
    """A file whose `n`-th write raises Ctrl-C in this process in the middle of the writer's work."""

    def __init__(self, f, n: int) -> None:
        self._f, self._left = f, n

    def write(self, data):
        self._left -= 1
        if self._left == 0:
            signal.raise_signal(signal.SIGINT)  # the handler runs at once: KeyboardInterrupt, unless held
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)


@pytest.fixture
def python_ctrl_c():
    """Ctrl-C raises KeyboardInterrupt, as in a Python program started from a terminal. A process started
    with SIGINT ignored (a background job of a non-interactive shell, `nohup`) never gets Python's handler,
    so a test that expects the interrupt states it rather than inheriting how the suite was launched."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def interrupting_open(monkeypatch, at_write: int) -> None:
    monkeypatch.setattr(recorder, "open", lambda *a, **k: InterruptingFile(builtins.open(*a, **k), at_write), raising=False)


def tick_until_interrupted(path: Path, ticks: list[int], **kw) -> None:
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=("wrist",), metadata={}, chunk_bytes=2048) | kw
    with SessionRecorder(path, **kw) as rec:  # type: ignore[arg-type]
        for i in range(200):
            rec.tick(i / 30, obs(i / 30, ("wrist",)), np.zeros(6), np.zeros(12), 4, 3, False)
            ticks.append(i)


def labels_in(path: Path) -> int:
    return sum(1 for _, channel, _ in make_reader(open(path, "rb")).iter_messages() if channel.topic == "/labels")


@pytest.mark.parametrize("at_write", [5, 6, 12])  # the recorder's set-up makes 4 writes, each chunk 3
def test_ctrl_c_while_a_chunk_is_written_leaves_a_readable_log(tmp_path: Path, monkeypatch, python_ctrl_c, at_write: int) -> None:
    """Ctrl-C (or SIGTERM, a live session's) that lands while the writer writes a chunk waits until the
    chunk is whole, so the log closes with every finished tick (without holding: a damaged record)."""
    path, ticks = tmp_path / "s.mcap", []
    interrupting_open(monkeypatch, at_write)
    with pytest.raises(KeyboardInterrupt):
        tick_until_interrupted(path, ticks)
    meta = session_metadata(path)  # a damaged record would raise here
    assert meta["summary"]["log.error"].startswith("KeyboardInterrupt")
    assert meta["summary"]["log.n_ticks"] == labels_in(path) == len(ticks) + 1  # the tick Ctrl-C landed in is whole, and kept
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is back


def test_an_ignored_ctrl_c_stays_ignored(tmp_path: Path, monkeypatch) -> None:
    """A process that ignores SIGINT (started in the background by a script) records on through it: the
    gate never stands in for an ignored signal, and leaves it ignored."""
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        path, ticks = tmp_path / "s.mcap", []
        interrupting_open(monkeypatch, 6)
        tick_until_interrupted(path, ticks)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)
    meta = session_metadata(path)
    assert "log.error" not in meta["summary"] and meta["summary"]["log.n_ticks"] == labels_in(path) == len(ticks) == 200


class Stop(Exception):
    pass


def test_a_handler_set_while_a_recorder_is_open_gets_the_signal(tmp_path: Path, monkeypatch, python_ctrl_c) -> None:
    """A program that installs its own SIGINT handler while a log is open (a recorder it never closed,
    then a second one) still gets Ctrl-C, after the chunk being written is whole: the gate forwards to
    the handler installed when it last took over, never one remembered from an earlier recorder."""
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=(), metadata={})
    left_open = SessionRecorder(tmp_path / "a.mcap", **kw)  # type: ignore[arg-type]
    calls = []

    def handler(signum, frame):
        calls.append(signum)
        raise Stop

    signal.signal(signal.SIGINT, handler)
    path, ticks = tmp_path / "b.mcap", []
    interrupting_open(monkeypatch, 6)
    with pytest.raises(Stop):
        tick_until_interrupted(path, ticks)
    left_open.close()
    assert calls == [signal.SIGINT]
    assert session_metadata(path)["summary"]["log.n_ticks"] == labels_in(path) == len(ticks) + 1
    assert signal.getsignal(signal.SIGINT) is handler  # the program's own handler, back in place


def test_misuse_is_refused(tmp_path: Path) -> None:
    kw = dict(arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=("wrist",))
    with pytest.raises(ValueError, match="'log.' prefix"):
        SessionRecorder(tmp_path / "a.mcap", metadata={"log.format": 2}, **kw)
    with pytest.raises(ValueError, match="unknown image codec 'gif'"):
        SessionRecorder(tmp_path / "a.mcap", metadata={}, image_codec="gif", **kw)
    with pytest.raises(ValueError, match="log epoch '2025-11-01 09:00'.*ISO 8601 UTC"):
        SessionRecorder(tmp_path / "a.mcap", metadata={}, epoch="2025-11-01 09:00", **kw)
    assert not (tmp_path / "a.mcap").exists()
    with pytest.raises(TypeError, match="not JSON serialisable"):
        SessionRecorder(tmp_path / "b.mcap", metadata={"when": object()}, **kw)
    assert not (tmp_path / "b.mcap").exists()
    with SessionRecorder(tmp_path / "c.mcap", metadata={}, **kw) as rec:
        with pytest.raises(ValueError, match="image_wrist"):
            rec.tick(0.0, obs(0.0), np.zeros(6), np.zeros(12), 4, 3, False)  # rendering was off
        with pytest.raises(ValueError, match="expected 6 values"):
            rec.arm_command(0.0, np.zeros(7), None, False)
        with pytest.raises(ValueError, match=r"expected \(H, W, 3\) RGB"):
            rec.tick(0.0, obs(0.0) | {"image_wrist": np.zeros((8, 10), np.uint8)}, np.zeros(6), np.zeros(12), 4, 3, False)
        rec.vr_sample(1.0, None)
        with pytest.raises(ValueError, match="went back"):
            rec.vr_sample(0.5, None)
    with pytest.raises(ValueError, match="closed"):
        rec.vr_sample(2.0, None)
    with open(tmp_path / "c.mcap", "rb") as f:  # the refused tick wrote nothing, not even its joint states
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts.get("/arm/joint_states", 0) == 0 and counts.get("/arm/command", 0) == 0 and counts["/vr/input"] == 1
    assert session_metadata(tmp_path / "c.mcap")["summary"]["log.n_ticks"] == 0


# fields every message of a schema must carry (proto3 has no `required`): message fields set, lists non-empty
REQUIRED = {
    "foxglove.PoseInFrame": ("timestamp", "pose", "frame_id"), "foxglove.JointStates": ("timestamp", "joints"),
    "foxglove.CompressedVideo": ("timestamp", "frame_id", "data", "format"), "dexcopilot.VRInput": ("timestamp",),
    "dexcopilot.JointCommand": ("timestamp", "name", "position"),
    "dexcopilot.Tensor": ("timestamp", "shape", "dtype", "nonzero"), "dexcopilot.Labels": ("timestamp",),
    "dexcopilot.Event": ("timestamp", "event"),
}  # fmt: skip


def test_every_message_validates_against_its_channel_schema(tmp_path: Path) -> None:
    """Each message parses with the FileDescriptorSet of its own channel's schema record, has no field
    that schema does not define, carries its required fields, and re-encodes to the same bytes."""
    from google.protobuf import unknown_fields

    path = tmp_path / "s.mcap"
    record(path, samples(12))
    with open(path, "rb") as f:
        reader = make_reader(f)
        seen: set[str] = set()
        n = 0
        for schema, ch, msg in reader.iter_messages():
            assert schema is not None and ch.message_encoding == schema.encoding == "protobuf"
            body = message_class(schema.name, schema.data).FromString(msg.data)
            assert len(unknown_fields.UnknownFieldSet(body)) == 0, ch.topic
            for field in REQUIRED[schema.name]:
                fd = body.DESCRIPTOR.fields_by_name[field]
                repeated_or_text = fd.is_repeated or not fd.message_type
                assert len(getattr(body, field)) > 0 if repeated_or_text else body.HasField(field), (ch.topic, field)
            if schema.name == "foxglove.JointStates":
                assert all(j.name and j.HasField("position") for j in body.joints), ch.topic
            assert body.SerializeToString() == msg.data  # nothing lost or reordered in a round trip
            seen.add(ch.topic)
            n += 1
        summary = reader.get_summary()
    assert summary is not None and n > 80
    assert seen == {c.topic for c in summary.channels.values()} - {"/events"}  # every channel of a session with one camera

"""Session log -> 30 Hz frames: exact in "previous" mode, never from the future, causal interpolation, errors."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from pipeline.data.mcap_convert import session_frames
from pipeline.data.schema import DatasetSchema, Source, arm_hand_schema
from pipeline.errors import DatasetError
from pipeline.sessionlog.reader import main, read_vr_samples, session_metadata
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.teleop.messages import Buttons, VRSample

ARM = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
HAND = tuple(f"j{i}" for i in range(12))
FINGERS = ("thumb", "index", "middle", "ring", "little")
HW = (12, 16)
SUB = 3  # 90 Hz VR sub-ticks per 30 Hz tick


@dataclass
class Session:
    """What was fed to the recorder, to build the expected frames from."""

    cameras: tuple[str, ...]
    tick_t: list[float] = field(default_factory=list)
    obs: list[dict[str, np.ndarray]] = field(default_factory=list)
    arm: list[np.ndarray] = field(default_factory=list)
    hand: list[np.ndarray] = field(default_factory=list)
    labels: list[tuple[int, int, bool]] = field(default_factory=list)
    vr: list[tuple[float, VRSample | None]] = field(default_factory=list)


def obs_at(gen: np.random.Generator, cameras: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A synthetic arm-mode env observation (dtypes as DexEnv's)."""
    f32 = np.float32
    obs = {
        "arm_qpos": gen.normal(size=6).astype(f32), "hand_qpos": gen.normal(size=12).astype(f32),
        "hand_effort": gen.normal(size=12).astype(f32), "hand_target": gen.normal(size=12).astype(f32),
        "ee_pose": gen.normal(size=7).astype(f32), "object_pose": gen.normal(size=7).astype(f32),
        "tactile_raw": gen.normal(size=(5, 10, 12, 3)).astype(f32),
        "tactile_force": gen.normal(size=(5, 3)).astype(f32),
        "tactile_slip": gen.random(5).astype(f32),
    }  # fmt: skip
    for cam in cameras:
        obs[f"image_{cam}"] = gen.integers(0, 256, (*HW, 3), dtype=np.uint8)
    return obs


def record(path: Path, cameras: tuple[str, ...] = (), n_ticks: int = 20, seed: int = 0, **kw: object) -> Session:
    """A synthetic session with the teleop loop's clocks: ticks at t = round(t + 1/30, 9) (drifts off the
    nominal grid, as pipeline/teleop/session.py does), VR and IK at t + j/90, a stale VR tick now and then."""
    gen = np.random.default_rng(seed)
    s = Session(cameras)
    with SessionRecorder(path, arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=cameras,
                         metadata={"task": "pick", "seed": seed}, **kw) as rec:  # fmt: skip
        t = 0.0
        for k in range(n_ticks):
            for j in range(SUB):
                ts = t + j / 90
                stale = (k * SUB + j) % 7 == 4
                sample = None if stale else VRSample(
                    t=100 + ts, seq=k * SUB + j, pose=gen.normal(size=7), buttons=Buttons(engage=k > 2, release=k == 9),
                    hand=gen.normal(size=12) if k % 2 else None,
                )  # fmt: skip
                rec.vr_sample(ts, sample)
                rec.arm_command(ts, gen.normal(size=6), None if stale else gen.normal(size=7), k > 2)
                s.vr.append((ts, sample))
            obs = obs_at(gen, cameras)
            arm, hand = gen.normal(size=6), gen.normal(size=12)
            labels = (int(Source.OPERATOR), int(Source.COPILOT if k < 10 else Source.OPERATOR), k >= 10)
            rec.tick(t, obs, arm, hand, *labels)
            s.tick_t.append(t)
            s.obs.append(obs)
            s.arm.append(arm)
            s.hand.append(hand)
            s.labels.append(labels)
            t = round(t + 1 / 30, 9)
    return s


def expected_frames(s: Session) -> dict[str, np.ndarray]:
    """The 30 Hz frames built directly from the recorder's inputs (one per tick)."""
    f32 = np.float32
    frames = {
        "observation.state": np.stack([np.concatenate([o["arm_qpos"], o["hand_qpos"]]) for o in s.obs]).astype(f32),
        "observation.effort": np.stack([o["hand_effort"] for o in s.obs]),
        "observation.tactile.raw": np.stack([o["tactile_raw"] for o in s.obs]),
        "observation.tactile.force": np.stack([o["tactile_force"] for o in s.obs]),
        "observation.tactile.slip": np.stack([o["tactile_slip"] for o in s.obs]),
        "action": np.stack([np.concatenate([a, h]) for a, h in zip(s.arm, s.hand, strict=True)]).astype(f32),
        "provenance.arm_source": np.array([[lab[0]] for lab in s.labels], dtype=np.int64),
        "provenance.hand_source": np.array([[lab[1]] for lab in s.labels], dtype=np.int64),
        "provenance.intervention": np.array([[int(lab[2])] for lab in s.labels], dtype=np.int64),
    }
    for cam in s.cameras:
        frames[f"observation.images.{cam}"] = np.stack([o[f"image_{cam}"] for o in s.obs])
    return frames


def schema_for(cameras: tuple[str, ...]) -> DatasetSchema:
    return arm_hand_schema(ARM, HAND, FINGERS, cameras, HW)


@pytest.mark.parametrize("cameras", [(), ("scene", "wrist")])
def test_previous_gives_exactly_the_tick_frames(tmp_path: Path, cameras: tuple[str, ...]) -> None:
    s = record(tmp_path / "s.mcap", cameras)
    schema = schema_for(cameras)
    frames, meta = session_frames(tmp_path / "s.mcap", schema, sync="previous")
    want = expected_frames(s)
    assert set(frames) == set(schema.keys)
    for key in schema.keys:
        assert frames[key].dtype == want[key].dtype and np.array_equal(frames[key], want[key]), key
    schema.check_frames(frames, "converted")
    assert meta["n_frames"] == len(s.tick_t) and meta["sync"] == "previous" and not meta["truncated"]
    assert np.allclose(meta["frame_times_s"], s.tick_t, atol=1e-9)
    assert meta["session"]["task"] == "pick" and meta["summary"]["log.n_ticks"] == len(s.tick_t)


def _clock_session(path: Path, tick_t: list[float]) -> None:
    """A session whose every joint value is its own tick time (s), to see which tick a frame took."""
    with SessionRecorder(path, arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=(), metadata={}) as rec:
        gen = np.random.default_rng(0)
        for t in tick_t:
            clock = {"arm_qpos": np.full(6, t), "hand_qpos": np.full(12, t), "hand_effort": np.full(12, t)}
            obs = obs_at(gen, ()) | clock
            rec.tick(t, obs, np.full(6, t), np.full(12, t), 4, 3, False)


def test_previous_never_uses_a_future_sample(tmp_path: Path) -> None:
    # jittered ticks (up to 4 ms late), a stall (ticks 10-12 lost), a drift of 1/3 ns per tick
    gen = np.random.default_rng(1)
    ticks = [k / 30 + (gen.uniform(0, 0.004) if k % 4 == 1 else -k / 3e9) for k in range(40) if k not in (10, 11, 12)]
    ticks[0] = 0.0
    _clock_session(tmp_path / "c.mcap", ticks)
    ns = np.array([int(round(t * 1e9)) for t in ticks])
    for fps in (30.0, 90.0):
        frames, meta = session_frames(tmp_path / "c.mcap", schema_for(()), fps=fps)
        frame_ns = np.round(np.array(meta["frame_times_s"]) * 1e9).astype(np.int64)
        nominal = np.round(np.arange(len(frame_ns)) * 1e9 / fps).astype(np.int64)
        assert np.all(np.abs(frame_ns - nominal) <= 0.25e9 / fps + 1)  # each frame sits on its clock slot
        latest = ns[np.searchsorted(ns, frame_ns, side="right") - 1]  # the latest tick at or before each frame
        for key in ("observation.state", "observation.effort", "action"):
            got = np.round(frames[key].astype(np.float64) * 1e9)
            assert np.all(got <= frame_ns[:, None] + 64), key  # float32 s: ~60 ns resolution at 1.3 s
            assert np.allclose(got, latest[:, None], rtol=0, atol=64), key
    frames, _ = session_frames(tmp_path / "c.mcap", schema_for(()), fps=30.0)
    # at 30 fps frame k is tick k, late (jittered) or early (drifted); through the stall frames 10-12 hold tick 9
    by_slot = [ticks[min(k, 9) if k in (10, 11, 12) else k - 3 * (k > 12)] for k in range(40)]
    assert np.allclose(frames["action"][:, 0], by_slot, rtol=0, atol=1e-7)


def test_interpolate_is_causal_and_between_neighbours(tmp_path: Path) -> None:
    gen = np.random.default_rng(2)
    ticks = sorted({0.0, *(k / 30 + gen.uniform(-0.01, 0.01) for k in range(1, 30))})
    _clock_session(tmp_path / "c.mcap", ticks)
    prev, _ = session_frames(tmp_path / "c.mcap", schema_for(()), sync="previous")
    frames, meta = session_frames(tmp_path / "c.mcap", schema_for(()), sync="interpolate")
    t_ns = np.array([int(round(t * 1e9)) for t in ticks])
    frame_ns = np.round(np.array(meta["frame_times_s"]) * 1e9).astype(np.int64)
    period = int(round(1e9 / 30))
    v = frames["observation.state"][:, 0].astype(np.float64)
    assert np.all(v <= frame_ns / 1e9 + 1e-6)  # never a value from after the frame time
    n_between = 0
    for ft, x in zip(frame_ns, v, strict=True):
        at = ft - period
        i = np.searchsorted(t_ns, at, side="right") - 1
        if i >= 0 and i + 1 < len(t_ns) and t_ns[i + 1] <= ft:
            n_between += 1
            assert ticks[i] - 1e-6 <= x <= ticks[i + 1] + 1e-6  # between the bracketing samples...
            assert x == pytest.approx(at / 1e9, abs=1e-6)  # ...and linear in time, one period back
        else:  # no causal bracket: the latest sample at or before the frame time is held
            assert x == pytest.approx(ticks[max(i, 0)], abs=1e-6)
    assert n_between > 20
    for key in ("provenance.arm_source", "provenance.hand_source", "provenance.intervention"):
        assert np.array_equal(frames[key], prev[key])  # labels are never interpolated


def test_read_vr_samples_and_metadata(tmp_path: Path) -> None:
    s = record(tmp_path / "s.mcap", n_ticks=8)
    got = read_vr_samples(tmp_path / "s.mcap")
    assert [t for t, _ in got] == pytest.approx([t for t, _ in s.vr], abs=1e-9)
    for (_, a), (_, b) in zip(got, s.vr, strict=True):
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            assert (a.t, a.seq, a.buttons) == (b.t, b.seq, b.buttons) and np.array_equal(a.pose, b.pose)
            assert (a.hand is None and b.hand is None) or np.array_equal(a.hand, b.hand)
    meta = session_metadata(tmp_path / "s.mcap")
    assert meta["session"]["seed"] == 0 and meta["session"]["log.arm_joints"] == list(ARM)
    assert meta["summary"]["log.n_stale"] == sum(x is None for _, x in s.vr)


def test_errors_name_the_file_and_the_channel(tmp_path: Path) -> None:
    missing = tmp_path / "nope.mcap"
    with pytest.raises(DatasetError, match="nope.mcap"):
        session_frames(missing, schema_for(()))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(DatasetError, match="junk.mcap.*not an MCAP"):
        read_vr_samples(junk)
    record(tmp_path / "s.mcap", n_ticks=3)
    with pytest.raises(DatasetError, match=r"s\.mcap.*'/camera/top'"):
        session_frames(tmp_path / "s.mcap", schema_for(("top",)))
    with pytest.raises(DatasetError, match="sync mode"):
        session_frames(tmp_path / "s.mcap", schema_for(()), sync="nearest")
    with pytest.raises(DatasetError, match="names in the log"):
        session_frames(tmp_path / "s.mcap", arm_hand_schema(ARM, tuple(f"k{i}" for i in range(12)), FINGERS, (), HW))


def rewrite(src: Path, dst: Path, drop_topic: str | None = None, drop_first_of: str | None = None) -> None:
    """Copy a log, leaving out one channel entirely or the first message of one."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as g:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(g)
        w.start()
        schema_ids = {sid: w.register_schema(sc.name, sc.encoding, sc.data) for sid, sc in summary.schemas.items()}
        channels = {
            cid: w.register_channel(ch.topic, ch.message_encoding, schema_ids[ch.schema_id], dict(ch.metadata))
            for cid, ch in summary.channels.items() if ch.topic != drop_topic
        }  # fmt: skip
        for rec in reader.iter_metadata():
            w.add_metadata(rec.name, dict(rec.metadata))
        seen: set[str] = set()
        for _, ch, msg in reader.iter_messages(log_time_order=False):
            first = ch.topic not in seen
            seen.add(ch.topic)
            if ch.id in channels and not (first and ch.topic == drop_first_of):
                w.add_message(channels[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()


def test_missing_channel_and_late_stream_are_errors(tmp_path: Path) -> None:
    record(tmp_path / "s.mcap", n_ticks=5)
    rewrite(tmp_path / "s.mcap", tmp_path / "no_cmd.mcap", drop_topic="/hand/command")
    with pytest.raises(DatasetError, match=r"no_cmd\.mcap.*no channel '/hand/command'"):
        session_frames(tmp_path / "no_cmd.mcap", schema_for(()))
    rewrite(tmp_path / "s.mcap", tmp_path / "late.mcap", drop_first_of="/hand/joint_states")
    with pytest.raises(DatasetError, match=r"late\.mcap.*'/hand/joint_states' has no message at or before frame 0"):
        session_frames(tmp_path / "late.mcap", schema_for(()))
    rewrite(tmp_path / "s.mcap", tmp_path / "copy.mcap")  # the rewrite itself loses nothing
    a, _ = session_frames(tmp_path / "s.mcap", schema_for(()))
    b, _ = session_frames(tmp_path / "copy.mcap", schema_for(()))
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_frames_start_at_the_first_tick(tmp_path: Path) -> None:
    with SessionRecorder(tmp_path / "s.mcap", arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=(),
                         metadata={}) as rec:  # fmt: skip
        rec.vr_sample(0.0, None)  # VR ticks before the first env tick are not frames
        rec.tick(0.5, obs_at(np.random.default_rng(0), ()), np.zeros(6), np.zeros(12), 4, 3, False)
    frames, meta = session_frames(tmp_path / "s.mcap", schema_for(()))
    assert meta["n_frames"] == 1 and meta["start_s"] == 0.5 and frames["action"].shape == (1, 18)


def test_truncated_log_converts_up_to_its_last_whole_chunk(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    s = record(path, n_ticks=30, chunk_bytes=32 * 1024)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])  # a crash: no summary, footer or last chunks
    frames, meta = session_frames(path, schema_for(()))
    n = meta["n_frames"]
    assert meta["truncated"] and 0 < n < len(s.tick_t) and meta["summary"] == {}
    assert session_metadata(path) == {"session": meta["session"], "summary": {}}
    assert 0 < len(read_vr_samples(path)) < len(s.vr)
    want = expected_frames(s)
    assert all(np.array_equal(frames[k], want[k][:n]) for k in frames)


def test_cli_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record(tmp_path / "s.mcap", ("wrist",), n_ticks=4)
    assert main([str(tmp_path / "s.mcap")]) == 0
    out = capsys.readouterr().out
    assert "/camera/wrist" in out and "foxglove.CompressedImage" in out and "metadata 'summary'" in out
    assert main([str(tmp_path / "missing.mcap")]) == 1

"""Session log -> 30 Hz frames: exact in "previous" mode (images within the PSNR bound), never from the
future, causal interpolation, truncation, epoch, determinism, errors."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.recording import command_offset
from pipeline.data.mcap_convert import check_roundtrip, session_frames
from pipeline.data.schema import DatasetSchema, Source, arm_hand_schema
from pipeline.errors import DatasetError
from pipeline.sessionlog.format import IMAGE_PSNR_BOUND_DB, epoch_ns
from pipeline.sessionlog.reader import load_log, main, read_vr_samples, session_metadata
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sessionlog.video import psnr
from pipeline.teleop.messages import Buttons, VRSample

ARM = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
HAND = tuple(f"j{i}" for i in range(12))
FINGERS = ("thumb", "index", "middle", "ring", "little")
HW = (48, 64)
SUB = 3  # 90 Hz VR sub-ticks per 30 Hz tick
EPOCH = "2025-11-01T00:00:00Z"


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
    targets: list[np.ndarray | None] = field(default_factory=list)  # the hand target each tick's commands drove toward
    target_region: tuple[float, float, float] = (0.05, -0.13, 0.06)


def render_like(gen: np.random.Generator, k: int) -> np.ndarray:
    """(H, W, 3) uint8 like a render: a shaded floor, a red block with anti-aliased edges moving a pixel a
    tick, faint noise (random pixels are no camera's images, and no video codec keeps them)."""
    h, w = HW
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    floor = np.stack([60 + 2 * yy, 90 + yy + xx, 120 + 1.5 * xx], axis=-1)
    x0 = 2 + k % (w - 12)

    def inside(a: np.ndarray, lo: float, hi: float) -> np.ndarray:  # 1 inside, 0 outside, a 2-pixel ramp
        return np.clip(np.minimum(a - lo, hi - a) / 2 + 0.5, 0, 1)

    block = (inside(yy, 10, 30) * inside(xx, x0, x0 + 10))[..., None]
    img = floor * (1 - block) + np.array([200.0, 40.0, 30.0]) * block + gen.normal(0, 1.0, floor.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def obs_at(gen: np.random.Generator, cameras: tuple[str, ...], k: int = 0) -> dict[str, np.ndarray]:
    """A synthetic arm-mode env observation (dtypes as DexEnv's)."""
    f32 = np.float32
    obs = {
        "arm_qpos": gen.normal(size=6).astype(f32), "hand_qpos": gen.normal(size=12).astype(f32),
        "hand_effort": gen.normal(size=12).astype(f32), "hand_target": gen.normal(size=12).astype(f32),
        "ee_pose": gen.normal(size=7).astype(f32), "object_pose": gen.normal(size=7).astype(f32),
        "ee_command": gen.normal(size=7).astype(f32),
        "tactile_raw": gen.normal(size=(5, 10, 12, 3)).astype(f32),
        "tactile_force": gen.normal(size=(5, 3)).astype(f32),
        "tactile_slip": gen.random(5).astype(f32),
    }  # fmt: skip
    obs["tactile_raw"][1:3] = 0.0  # fingers off contact, as most are most of the time
    obs["tactile_raw"][0, 0, 0] = (-0.0, 0.0, -0.0)  # a negative zero must come back as one
    for cam in cameras:
        obs[f"image_{cam}"] = render_like(gen, k)
    return obs


def record(path: Path, cameras: tuple[str, ...] = (), n_ticks: int = 20, seed: int = 0, **kw: object) -> Session:
    """A synthetic session with the teleop loop's clocks: ticks at t = round(t + 1/30, 9) (drifts off the
    nominal grid, as pipeline/teleop/session.py does), VR and IK at t + j/90, a stale VR tick now and then."""
    gen = np.random.default_rng(seed)
    s = Session(cameras)
    with SessionRecorder(path, arm_joints=ARM, hand_joints=HAND, fingers=FINGERS, cameras=cameras,
                         metadata={"task": "pick", "seed": seed, "target_region": list(s.target_region)}, epoch=EPOCH, **kw) as rec:  # type: ignore[arg-type]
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
                q, target = gen.normal(size=6), None if stale else gen.normal(size=7)
                rec.arm_command(ts, q, target, k > 2)
                s.vr.append((ts, sample))
                if j == 0:
                    s.targets.append(target)
            obs = obs_at(gen, cameras, k)
            arm, hand = gen.normal(size=6), gen.normal(size=12)
            labels = (int(Source.OPERATOR), int(Source.COPILOT if k < 10 else Source.OPERATOR), k >= 10)
            target = s.targets[-1]
            rec.tick(t, obs, arm, hand, *labels, ee_target=target, perturbation=None if target is None else target[:6] * 0.01)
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
        "observation.ee_pose": np.stack([o["ee_pose"] for o in s.obs]),
        "observation.ee_command_offset": np.stack([command_offset(o["ee_pose"], o["ee_command"]) for o in s.obs]),
        "observation.effort": np.stack([o["hand_effort"] for o in s.obs]),
        "observation.tactile.raw": np.stack([o["tactile_raw"] for o in s.obs]),
        "observation.tactile.force": np.stack([o["tactile_force"] for o in s.obs]),
        "observation.tactile.slip": np.stack([o["tactile_slip"] for o in s.obs]),
        "action": np.stack([np.concatenate([a, h]) for a, h in zip(s.arm, s.hand, strict=True)]).astype(f32),
        "command.ee_target": np.stack([o["ee_pose"] if t is None else t for o, t in zip(s.obs, s.targets, strict=True)]).astype(f32),
        "command.ee_perturbation": np.stack([np.zeros(6, f32) if t is None else (t[:6] * 0.01).astype(f32) for t in s.targets]),
        "privileged.object_pose": np.stack([o["object_pose"] for o in s.obs]),
        "privileged.target_region": np.tile(np.asarray(s.target_region, f32), (len(s.obs), 1)),
        "provenance.arm_source": np.array([[lab[0]] for lab in s.labels], dtype=np.int64),
        "provenance.hand_source": np.array([[lab[1]] for lab in s.labels], dtype=np.int64),
        "provenance.intervention": np.array([[int(lab[2])] for lab in s.labels], dtype=np.int64),
    }
    for cam in s.cameras:
        frames[f"observation.images.{cam}"] = np.stack([o[f"image_{cam}"] for o in s.obs])
    return frames


def schema_for(cameras: tuple[str, ...]) -> DatasetSchema:
    return arm_hand_schema(ARM, HAND, FINGERS, cameras, HW)


def assert_frames_match(frames: dict[str, np.ndarray], want: dict[str, np.ndarray], lossless: bool = False) -> list[float]:
    """Every non-image feature bit for bit; every image within the PSNR bound (exact if `lossless`).
    Returns the images' PSNRs."""
    assert set(frames) == set(want)
    psnrs = []
    for key, value in want.items():
        got = frames[key]
        assert got.dtype == value.dtype and got.shape == value.shape, key
        if key.startswith("observation.images.") and not lossless:
            psnrs += [psnr(a, b) for a, b in zip(got, value, strict=True)]
            assert min(psnrs) >= IMAGE_PSNR_BOUND_DB, (key, min(psnrs))
        else:
            assert got.tobytes() == value.tobytes(), key  # bit-exact, -0.0 and NaN included
    return psnrs


@pytest.mark.parametrize(("cameras", "codec"), [((), "h264"), (("scene", "wrist"), "h264"), (("wrist",), "png"), (("wrist",), "jpeg")])
def test_previous_gives_exactly_the_tick_frames(tmp_path: Path, cameras: tuple[str, ...], codec: str) -> None:
    s = record(tmp_path / "s.mcap", cameras, image_codec=codec)
    schema = schema_for(cameras)
    frames, meta = session_frames(tmp_path / "s.mcap", schema, sync="previous")
    assert set(frames) == set(schema.keys)
    psnrs = assert_frames_match(frames, expected_frames(s), lossless=codec == "png")
    assert not cameras or codec == "png" or 0 < len(psnrs) and max(psnrs) < 100  # lossy, yet within the bound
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


@pytest.mark.parametrize("cameras", [(), ("wrist",)])
def test_truncated_log_converts_up_to_its_last_whole_chunk(tmp_path: Path, cameras: tuple[str, ...]) -> None:
    path = tmp_path / "s.mcap"
    s = record(path, cameras, n_ticks=30, chunk_bytes=8 * 1024)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])  # a crash: no summary, footer or last chunks
    frames, meta = session_frames(path, schema_for(cameras))
    n = meta["n_frames"]
    assert meta["truncated"] and 0 < n < len(s.tick_t) and meta["summary"] == {}
    assert session_metadata(path) == {"session": meta["session"], "summary": {}}
    assert 0 < len(read_vr_samples(path)) < len(s.vr)
    want = expected_frames(s)
    assert_frames_match(frames, {k: v[:n] for k, v in want.items()})  # the video decodes up to the cut


def test_log_time_is_the_epoch_plus_session_time(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    s = record(tmp_path / "s.mcap", n_ticks=4)
    with open(tmp_path / "s.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_start_time == epoch_ns(EPOCH) == 1_761_955_200 * 10**9  # Foxglove opens it on 2025-11-01
    log = load_log(tmp_path / "s.mcap")
    assert np.array_equal(log.streams["/labels"].times, [round(t * 1e9) for t in s.tick_t])  # the reader gives session time
    assert session_metadata(tmp_path / "s.mcap")["session"]["log.epoch"] == EPOCH


def test_the_same_session_gives_the_same_bytes(tmp_path: Path) -> None:
    record(tmp_path / "a.mcap", ("scene", "wrist"), n_ticks=12)
    record(tmp_path / "b.mcap", ("scene", "wrist"), n_ticks=12)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_a_log_of_another_format_is_refused_by_name(tmp_path: Path) -> None:
    from mcap.writer import Writer

    old = tmp_path / "old.mcap"
    with open(old, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("session", {"log.format": "2", "task": '"pick"'})
        w.finish()
    with pytest.raises(DatasetError, match=r"old\.mcap: session log format 2, but this reader reads format 3"):
        session_frames(old, schema_for(()))
    with pytest.raises(DatasetError, match="format 2"):
        read_vr_samples(old)
    assert session_metadata(old)["session"]["task"] == "pick"  # metadata of any format still reads
    assert main([str(old)]) == 0  # and so does the summary


def test_check_roundtrip_holds_images_to_the_psnr_bound(tmp_path: Path) -> None:
    schema = schema_for(("wrist",))
    s = record(tmp_path / "s.mcap", ("wrist",), n_ticks=6)
    store = EpisodeStore(tmp_path / "staging", schema)
    store.put(EpisodeMeta(index=0, source="teleop", task="pick", object_name="x", seed=0, success=True), expected_frames(s))
    out = check_roundtrip(store, lambda i: tmp_path / "s.mcap", schema, 30.0)
    assert out["identical"] == out["checked"] == 1 and IMAGE_PSNR_BOUND_DB <= out["image_psnr_min_db"] < 100
    bad = expected_frames(s)
    bad["observation.images.wrist"] = 255 - bad["observation.images.wrist"]  # not what was recorded
    store.put(EpisodeMeta(index=0, source="teleop", task="pick", object_name="x", seed=0, success=True), bad, overwrite=True)
    with pytest.raises(DatasetError, match=rf"episodes \[0\].*within {IMAGE_PSNR_BOUND_DB} dB"):
        check_roundtrip(store, lambda i: tmp_path / "s.mcap", schema, 30.0)


def test_cli_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record(tmp_path / "s.mcap", ("wrist",), n_ticks=4)
    assert main([str(tmp_path / "s.mcap")]) == 0
    out = capsys.readouterr().out
    assert "/camera/wrist" in out and "foxglove.CompressedVideo" in out and "metadata 'summary'" in out
    assert "format 3" in out and "container" in out
    assert main([str(tmp_path / "missing.mcap")]) == 1

"""Converts a session log (MCAP) into LeRobot-ready 30 Hz frames of the arm_hand schema, causally.

Every non-image feature comes back exactly as the recorder had it; camera images come back from
H.264 within IMAGE_PSNR_BOUND_DB (pipeline/sessionlog/format.py) of the rendered ones, and exactly
from PNG. docs/session_logs.md describes the topics and the time synchronisation;
pipeline/sessionlog/reader.py reads the log itself.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.data.episodes import EpisodeStore
from pipeline.data.recording import command_offset
from pipeline.data.schema import (
    ACTION,
    ARM_SOURCE,
    EE_PERTURBATION,
    EE_TARGET,
    HAND_SOURCE,
    INTERVENTION,
    OBS_EE_COMMAND_OFFSET,
    OBS_EE_POSE,
    OBS_EFFORT,
    OBS_IMAGES_PREFIX,
    OBS_STATE,
    OBS_TACTILE_FORCE,
    OBS_TACTILE_RAW,
    OBS_TACTILE_SLIP,
    PRIV_OBJECT_POSE,
    PRIV_TARGET_REGION,
    DatasetSchema,
)
from pipeline.errors import DatasetError
from pipeline.sessionlog.format import (
    ARM_ACTION,
    ARM_STATE,
    CAMERA_PREFIX,
    EE_COMMAND,
    EE_POSE,
    EE_PERTURBATION as EE_PERTURBATION_TOPIC,
    EE_TARGET as EE_TARGET_TOPIC,
    HAND_COMMAND,
    HAND_STATE,
    IMAGE_PSNR_BOUND_DB,
    LABELS,
    OBJECT_POSE,
    TACTILE_FORCE,
    TACTILE_RAW,
    TACTILE_SLIP,
    pose_from_message,
    tensor_from_message,
)
from pipeline.sessionlog.reader import SessionLog, Stream, load_log, log_metadata
from pipeline.sessionlog.schemas import JOINT_STATES_SCHEMA
from pipeline.sessionlog.video import decode_images, psnr

SYNC_MODES = ("previous", "interpolate")
# A frame is the tick (/labels stamp) nearest its nominal time t0 + k/fps when one lies within this
# fraction of a frame period: a loop's clock drifts from the nominal grid (t = round(t + 1/30, 9)
# loses 1/3 ns a tick) and jitters, and a strict "previous" at a nominal time a hair before its tick
# would take the tick before it. Where no tick is that close (a stall), the frame keeps its nominal time.
SNAP_FRACTION = 0.25
# ---------------------------------------------------------------- time synchronisation


def _frame_clock(labels: Stream, fps: float, path: Path) -> np.ndarray:
    """(T,) int64 frame times, ns: t0 + k/fps from the first /labels stamp to the last, each replaced by
    the tick nearest it when that is within SNAP_FRACTION of a period (see there)."""
    if labels.times.size == 0:
        raise DatasetError(f"{path}: channel {LABELS!r} has no messages: the session has no ticks to convert")
    if not fps > 0:
        raise DatasetError(f"fps must be > 0, got {fps}")
    step = 1e9 / fps
    snap = int(SNAP_FRACTION * step)
    t0, t_end = int(labels.times[0]), int(labels.times[-1])
    nominal = t0 + np.round(np.arange(int((t_end - t0 + snap) // step) + 2) * step).astype(np.int64)
    nominal = nominal[nominal <= t_end + snap]
    after = np.clip(np.searchsorted(labels.times, nominal), 0, labels.times.size - 1)
    before = np.clip(after - 1, 0, None)
    closer = np.abs(labels.times[before] - nominal) <= np.abs(labels.times[after] - nominal)
    ticks = labels.times[np.where(closer, before, after)]
    return np.where(np.abs(ticks - nominal) <= snap, ticks, nominal)


def _previous(stream: Stream, frame_ns: np.ndarray, path: Path) -> np.ndarray:
    """(T,) index of each frame's latest message with log_time <= the frame time (integer ns)."""
    idx = np.searchsorted(stream.times, frame_ns, side="right") - 1
    if (idx < 0).any():
        k = int(np.argmax(idx < 0))
        first = f"its first message is at {stream.times[0] / 1e9:.9f} s" if stream.times.size else "it has no messages"
        raise DatasetError(
            f"{path}: stream {stream.topic!r} has no message at or before frame {k} "
            f"(t={frame_ns[k] / 1e9:.9f} s); {first}"
        )
    return idx


def _interpolate(stream: Stream, values: np.ndarray, frame_ns: np.ndarray, path: Path) -> np.ndarray:
    """Causal linear interpolation: each frame evaluates the stream at (frame time - one stream period)
    between the messages around that instant, using only messages stamped <= the frame time; where
    the later neighbour is stamped after the frame time (a gap) it holds the earlier one, and before
    the second message it holds the first. values: (N, ...) -> (T, ...) float64."""
    _previous(stream, frame_ns, path)  # every frame has some message at or before it
    n = stream.times.size
    period = int(round(1e9 / stream.rate_hz)) if stream.rate_hz > 0 else 0
    at = frame_ns - period
    i = np.searchsorted(stream.times, at, side="right") - 1
    a, b = np.clip(i, 0, n - 1), np.clip(i + 1, 0, n - 1)
    ta, tb = stream.times[a], stream.times[b]
    between = (i >= 0) & (i + 1 < n) & (tb <= frame_ns) & (tb > ta)
    w = np.where(between, (at - ta) / np.where(tb > ta, tb - ta, 1), 0.0)
    w = w.reshape(-1, *([1] * (values.ndim - 1)))
    va, vb = values[a].astype(np.float64), values[b].astype(np.float64)
    return va + w * (vb - va)


# ---------------------------------------------------------------- frames


def _field(stream: Stream, name: str, path: Path) -> np.ndarray:
    """(N, n) float64 of a joint field of every message: `position` or `effort` of a foxglove.JointStates
    (one value per joint), `position` of a dexcopilot.JointCommand."""
    try:
        if stream.schema == JOINT_STATES_SCHEMA:
            rows = [[getattr(j, name) for j in m.joints] for m in stream.messages()]
        else:
            rows = [list(getattr(m, name)) for m in stream.messages()]
        return np.array(rows, dtype=np.float64).reshape(len(stream.data), -1)
    except (AttributeError, ValueError, TypeError) as e:
        raise DatasetError(f"{path}: stream {stream.topic!r}: field {name!r} is missing or ragged ({e})") from None


def _names(stream: Stream, prefix: str, path: Path) -> list[str]:
    if not stream.data:
        raise DatasetError(f"{path}: stream {stream.topic!r} has no messages")
    m = stream.message(0)
    names = [j.name for j in m.joints] if stream.schema == JOINT_STATES_SCHEMA else list(m.name)
    return [prefix + n for n in names]


class _Converter:
    """Builds one feature at a time from the log on the frame clock, in the chosen sync mode."""

    def __init__(self, log: SessionLog, frame_ns: np.ndarray, sync: str) -> None:
        self.log, self.frame_ns, self.sync = log, frame_ns, sync

    def numeric(self, topic: str, values: Callable[[Stream], np.ndarray], key: str) -> np.ndarray:
        s = self.log.stream(topic, key)
        v = values(s)
        if self.sync == "interpolate":
            return _interpolate(s, v, self.frame_ns, self.log.path)
        return v[_previous(s, self.frame_ns, self.log.path)]

    def joints(self, topic: str, name: str, key: str) -> np.ndarray:
        return self.numeric(topic, lambda s: _field(s, name, self.log.path), key)

    def tensor(self, topic: str, key: str) -> np.ndarray:
        def values(s: Stream) -> np.ndarray:
            try:
                return np.stack([tensor_from_message(m) for m in s.messages()])
            except (KeyError, ValueError) as e:
                raise DatasetError(f"{self.log.path}: stream {topic!r}: bad tensor message ({e})") from None

        return self.numeric(topic, values, key)

    def pose(self, topic: str, key: str) -> np.ndarray:
        return self.numeric(topic, lambda s: np.stack([pose_from_message(m) for m in s.messages()]), key)

    def labels(self, name: str, key: str) -> np.ndarray:
        s = self.log.stream(LABELS, key)
        idx = _previous(s, self.frame_ns, self.log.path)  # ints are never interpolated
        messages = s.messages()
        return np.array([int(getattr(messages[i], name)) for i in idx], dtype=np.int64)[:, None]

    def image(self, camera: str, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """(T, H, W, 3) uint8: each frame's latest image; an H.264 stream is decoded from its start."""
        s = self.log.stream(CAMERA_PREFIX + camera, key)
        idx = _previous(s, self.frame_ns, self.log.path)  # images are never interpolated
        messages = s.messages()[: int(idx.max()) + 1]
        formats = sorted({m.format for m in messages})
        if len(formats) != 1:
            raise DatasetError(f"{self.log.path}: stream {s.topic!r} mixes image formats {formats}")
        try:
            images = decode_images(formats[0], [m.data for m in messages], shape=(shape[0], shape[1]))
        except ValueError as e:
            raise DatasetError(f"{self.log.path}: stream {s.topic!r}: {e}") from None
        return np.stack([images[int(i)] for i in idx])

    def check_names(self, schema: DatasetSchema, key: str, parts: Sequence[tuple[str, str]]) -> None:
        got = [n for topic, prefix in parts for n in _names(self.log.stream(topic, key), prefix, self.log.path)]
        want = list(schema[key].names or ())
        if got != want:
            raise DatasetError(f"{self.log.path}: {key} names in the log {got} differ from schema {schema.id}'s {want}")


def session_frames(
    path: Path, schema: DatasetSchema, fps: float = 30.0, sync: str = "previous"
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One episode's frames `(T, *shape)` keyed by `schema`'s keys (checked with `schema.check_frames`).

    schema: an `arm_hand_schema` (its cameras must be in the log). The frame clock runs at `fps` from
    the first /labels stamp to the last: frame k is the tick nearest t0 + k/fps (within a quarter period,
    else that nominal time; its time is in "frame_times_s").
    observation.state = [/arm/joint_states | /hand/joint_states] positions, observation.effort = hand
    efforts, tactile from the /tactile tensors, images from /camera/<name> (H.264, JPEG or PNG), action =
    [/arm/action | /hand/command], observation.ee_pose from /ee/pose, observation.ee_command_offset
    from /ee/command and /ee/pose, command.ee_target from /arm/ee_target, command.ee_perturbation from /arm/ee_perturbation, privileged.object_pose from
    /object/pose, privileged.target_region from the session metadata's `target_region` (zeros for a
    session without one), provenance.* from /labels (int64).

    Time synchronisation never uses data stamped after the frame time:
    - "previous": per stream, the latest message with log_time <= the frame time (integer ns); a stream
      with none raises a DatasetError naming it and the time.
    - "interpolate": numeric vectors are evaluated at (frame time - one stream period, from the channel's
      `rate_hz`) by linear interpolation between the messages around that instant; a neighbour stamped
      after the frame time is never used (the earlier one is held). This adds one period of latency to
      every interpolated stream (33 ms for the 30 Hz ones, which "previous" takes exactly at their tick),
      while images and labels still take "previous" at the frame time.
    Returns (frames, metadata): metadata has "session" and "summary" (see `pipeline.sessionlog.reader.session_metadata`), "fps",
    "sync", "n_frames", "start_s", "end_s", "frame_times_s" (session s), "truncated" (the log was cut off).
    Raises DatasetError for a missing or non-MCAP file, a missing channel, or names differing from the schema.
    """
    if sync not in SYNC_MODES:
        raise DatasetError(f"unknown sync mode {sync!r}; known: {', '.join(SYNC_MODES)}")
    cams = [k.removeprefix(OBS_IMAGES_PREFIX) for k in schema.keys if k.startswith(OBS_IMAGES_PREFIX)]
    wanted = {ARM_STATE, HAND_STATE, ARM_ACTION, HAND_COMMAND, TACTILE_RAW, TACTILE_FORCE, TACTILE_SLIP, LABELS, EE_POSE, EE_COMMAND, EE_TARGET_TOPIC, EE_PERTURBATION_TOPIC, OBJECT_POSE}
    wanted |= {CAMERA_PREFIX + c for c in cams}
    log = load_log(path, keep=wanted.__contains__)
    meta = log_metadata(log)
    frame_ns = _frame_clock(log.stream(LABELS, "the frame clock"), fps, log.path)
    c = _Converter(log, frame_ns, sync)
    builders: dict[str, Callable[[], np.ndarray]] = {
        OBS_STATE: lambda: np.concatenate(
            [c.joints(ARM_STATE, "position", OBS_STATE), c.joints(HAND_STATE, "position", OBS_STATE)], axis=1
        ),
        OBS_EFFORT: lambda: c.joints(HAND_STATE, "effort", OBS_EFFORT),
        OBS_TACTILE_RAW: lambda: c.tensor(TACTILE_RAW, OBS_TACTILE_RAW),
        OBS_TACTILE_FORCE: lambda: c.tensor(TACTILE_FORCE, OBS_TACTILE_FORCE),
        OBS_TACTILE_SLIP: lambda: c.tensor(TACTILE_SLIP, OBS_TACTILE_SLIP),
        ACTION: lambda: np.concatenate(
            [c.joints(ARM_ACTION, "position", ACTION), c.joints(HAND_COMMAND, "position", ACTION)], axis=1
        ),
        OBS_EE_POSE: lambda: c.pose(EE_POSE, OBS_EE_POSE),
        OBS_EE_COMMAND_OFFSET: lambda: np.stack([command_offset(p, q) for p, q in zip(
            c.pose(EE_POSE, OBS_EE_COMMAND_OFFSET), c.pose(EE_COMMAND, OBS_EE_COMMAND_OFFSET), strict=True)]),
        EE_TARGET: lambda: c.pose(EE_TARGET_TOPIC, EE_TARGET),
        EE_PERTURBATION: lambda: c.tensor(EE_PERTURBATION_TOPIC, EE_PERTURBATION),
        PRIV_OBJECT_POSE: lambda: c.pose(OBJECT_POSE, PRIV_OBJECT_POSE),
        PRIV_TARGET_REGION: lambda: np.tile(np.asarray(meta["session"].get("target_region") or np.zeros(3), dtype=np.float64), (frame_ns.size, 1)),
        ARM_SOURCE: lambda: c.labels("arm_source", ARM_SOURCE),
        HAND_SOURCE: lambda: c.labels("hand_source", HAND_SOURCE),
        INTERVENTION: lambda: c.labels("intervention", INTERVENTION),
    }
    named = {
        OBS_STATE: ((ARM_STATE, "arm."), (HAND_STATE, "hand.")), OBS_EFFORT: ((HAND_STATE, "hand."),),
        ACTION: ((ARM_ACTION, "arm."), (HAND_COMMAND, "hand.")),
    }  # fmt: skip
    for key, parts in named.items():
        if key in schema.keys:
            c.check_names(schema, key, parts)
    frames: dict[str, np.ndarray] = {}
    for f in schema.features:
        if f.key.startswith(OBS_IMAGES_PREFIX):
            frames[f.key] = c.image(f.key.removeprefix(OBS_IMAGES_PREFIX), f.key, f.shape)
        elif f.key in builders:
            a = builders[f.key]()
            frames[f.key] = a if f.dtype == "int64" else a.astype(np.float32)
        else:
            raise DatasetError(f"schema {schema.id}: feature {f.key!r} has no stream in a session log")
    frames = schema.check_frames(frames, str(log.path))
    meta |= {
        "fps": fps, "sync": sync, "n_frames": int(frame_ns.size), "start_s": frame_ns[0] / 1e9,
        "end_s": frame_ns[-1] / 1e9, "frame_times_s": (frame_ns / 1e9).tolist(), "truncated": log.truncated,
    }  # fmt: skip
    return frames, meta


def check_roundtrip(store: EpisodeStore, log_of: Callable[[int], Path], schema: DatasetSchema, fps: float) -> dict[str, Any]:
    """Convert every staged episode's session log (`log_of(index)`) back to frames: every non-image
    feature must equal the frames the recorder staged exactly, and every camera frame must be within
    IMAGE_PSNR_BOUND_DB of the staged (rendered) one. Raises DatasetError naming the episodes that
    differ. "identical" counts the episodes that pass; "image_psnr_min_db" is the worst frame (None:
    no cameras, or lossless ones)."""
    checked, bad, worst = 0, [], float("inf")
    for index in store.done_indices():
        staged = store.load(index).frames
        converted, _ = session_frames(log_of(index), schema, fps=fps, sync="previous")
        checked += 1
        ok = set(staged) == set(converted)
        for key in sorted(staged) if ok else ():
            a, b = staged[key], converted[key]
            if key.startswith(OBS_IMAGES_PREFIX) and a.shape == b.shape:
                low = min((psnr(x, y) for x, y in zip(a, b, strict=True)), default=float("inf"))
                worst = min(worst, low)
                ok = ok and low >= IMAGE_PSNR_BOUND_DB
            else:
                ok = ok and np.array_equal(a, b)
        if not ok:
            bad.append(index)
    if bad:
        raise DatasetError(
            f"{store.root}: the MCAP logs of episodes {bad[:10]} do not convert back to the recorded frames "
            f"(non-image features exactly, images within {IMAGE_PSNR_BOUND_DB} dB PSNR)"
        )
    return {
        "checked": checked, "identical": checked, "sync": "previous", "image_psnr_bound_db": IMAGE_PSNR_BOUND_DB,
        "image_psnr_min_db": None if worst == float("inf") else round(worst, 2),
    }  # fmt: skip

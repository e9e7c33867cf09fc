"""Reads a session log (MCAP, pipeline/teleop/recorder.py) back: LeRobot-ready 30 Hz frames, VR samples, metadata.

`python -m pipeline.data.mcap_convert LOG --info` prints the log's channels, message counts, times
and metadata records. docs/session_logs.md describes the topics and the time synchronisation.
"""

from __future__ import annotations

import argparse
import base64
import json
import struct
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from pipeline.data.schema import (
    ACTION,
    ARM_SOURCE,
    HAND_SOURCE,
    INTERVENTION,
    OBS_EFFORT,
    OBS_STATE,
    OBS_TACTILE_FORCE,
    OBS_TACTILE_RAW,
    OBS_TACTILE_SLIP,
    DatasetSchema,
)
from pipeline.errors import DatasetError
from pipeline.teleop.messages import Buttons, VRSample
from pipeline.teleop.log_format import (
    ARM_ACTION,
    ARM_STATE,
    CAMERA_PREFIX,
    HAND_COMMAND,
    HAND_STATE,
    LABELS,
    SESSION_RECORD,
    SUMMARY_RECORD,
    TACTILE_FORCE,
    TACTILE_RAW,
    TACTILE_SLIP,
    VR_INPUT,
    VR_POSE,
    VR_STATUS,
    image_from_png,
    pose_from_message,
    tensor_from_message,
)

SYNC_MODES = ("previous", "interpolate")
IMAGE_KEY_PREFIX = "observation.images."
# A frame is the tick (/labels stamp) nearest its nominal time t0 + k/fps when one lies within this
# fraction of a frame period: a loop's clock drifts from the nominal grid (t = round(t + 1/30, 9)
# loses 1/3 ns a tick) and jitters, and a strict "previous" at a nominal time a hair before its tick
# would take the tick before it. Where no tick is that close (a stall), the frame keeps its nominal time.
SNAP_FRACTION = 0.25
# what reading a cut-off record raises (a short read, then garbage lengths, compressed data or strings)
_TRUNCATED = (EndOfFile, struct.error, zstandard.ZstdError, UnicodeDecodeError)


@dataclass
class _Stream:
    """One channel's messages in log-time order (stable: equal stamps keep their write order)."""

    topic: str
    schema: str
    metadata: dict[str, str]
    times: np.ndarray  # (N,) int64 log_time, ns of session time
    data: list[bytes]
    _decoded: list[dict[str, Any]] | None = field(default=None, repr=False)

    @property
    def rate_hz(self) -> float:
        """The stream's declared rate (channel metadata), else its median rate; 0 if unknown."""
        if "rate_hz" in self.metadata:
            return float(self.metadata["rate_hz"])
        gaps = np.diff(self.times)
        return 1e9 / float(np.median(gaps)) if gaps.size and np.median(gaps) > 0 else 0.0

    def message(self, i: int) -> dict[str, Any]:
        return self.messages()[i] if self._decoded is not None else json.loads(self.data[i])

    def messages(self) -> list[dict[str, Any]]:
        if self._decoded is None:
            self._decoded = [json.loads(d) for d in self.data]
        return self._decoded


@dataclass
class _Log:
    path: Path
    streams: dict[str, _Stream]
    records: dict[str, dict[str, str]]  # metadata records by name
    truncated: bool

    def stream(self, topic: str, needed_for: str) -> _Stream:
        if topic not in self.streams:
            raise DatasetError(
                f"{self.path}: session log has no channel {topic!r} (needed for {needed_for}); "
                f"its channels: {', '.join(sorted(self.streams)) or 'none'}"
            )
        return self.streams[topic]


def _load(path: Path, keep: Callable[[str], bool] = lambda topic: True) -> _Log:
    """Read the whole log linearly (so a log cut off by a crash still reads up to its last whole chunk);
    message bytes are kept only for topics where `keep(topic)`."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: no such session log")
    schemas: dict[int, str] = {}
    channels: dict[int, Channel] = {}
    messages: dict[int, list[tuple[int, bytes]]] = {}
    records: dict[str, dict[str, str]] = {}
    truncated, n_records = False, 0
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                n_records += 1
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if rec.channel_id in channels and keep(channels[rec.channel_id].topic):
                        messages.setdefault(rec.channel_id, []).append((rec.log_time, rec.data))
                elif isinstance(rec, Metadata):
                    records[rec.name] = dict(rec.metadata)
        except CRCValidationError as e:  # before _TRUNCATED: a whole chunk whose bytes changed
            raise DatasetError(f"{path}: corrupt session log ({e})") from None
        except _TRUNCATED:
            if n_records == 0:
                raise DatasetError(f"{path}: not an MCAP file (empty or cut off before its header)") from None
            truncated = True
        except McapError as e:  # bad magic, a garbage record
            raise DatasetError(f"{path}: not an MCAP file, or a corrupt one ({e})") from None
    streams = {}
    for cid, ch in channels.items():
        rows = messages.get(cid, [])
        times = np.array([t for t, _ in rows], dtype=np.int64)
        order = np.argsort(times, kind="stable")
        streams[ch.topic] = _Stream(
            ch.topic, schemas.get(ch.schema_id, ""), dict(ch.metadata), times[order], [rows[i][1] for i in order]
        )
    return _Log(path, streams, records, truncated)


def _parse_record(raw: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in raw.items():
        try:
            out[k] = json.loads(v)
        except json.JSONDecodeError:  # a record not written by the recorder: keep its text
            out[k] = v
    return out


def _metadata(log: _Log) -> dict[str, Any]:
    if SESSION_RECORD not in log.records:
        raise DatasetError(
            f"{log.path}: session log has no {SESSION_RECORD!r} metadata record; was it written by SessionRecorder?"
        )
    # no "summary" record: the session was not closed (crash); the log still reads
    summary = _parse_record(log.records.get(SUMMARY_RECORD, {}))
    return {"session": _parse_record(log.records[SESSION_RECORD]), "summary": summary}


def session_metadata(path: Path) -> dict[str, Any]:
    """{"session": ..., "summary": ...}: the two metadata records, values parsed back from JSON. The summary
    is {} for a session that was never closed; both carry the recorder's own `log.*` keys."""
    path = Path(path)
    if path.is_file():
        try:  # a closed log indexes its metadata: read just those records, not every chunk
            with open(path, "rb") as f:
                reader = SeekingReader(f)
                summary = reader.get_summary()
                if summary is not None and summary.metadata_indexes:
                    records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
                    return _metadata(_Log(path, {}, records, truncated=False))
        except (*_TRUNCATED, McapError, OSError, ValueError):
            pass  # no usable footer (a crash, or not an MCAP): read the log linearly below, which says why
    return _metadata(_load(path, keep=lambda topic: False))


# ---------------------------------------------------------------- time synchronisation


def _frame_clock(labels: _Stream, fps: float, path: Path) -> np.ndarray:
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


def _previous(stream: _Stream, frame_ns: np.ndarray, path: Path) -> np.ndarray:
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


def _interpolate(stream: _Stream, values: np.ndarray, frame_ns: np.ndarray, path: Path) -> np.ndarray:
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


def _field(stream: _Stream, name: str, path: Path) -> np.ndarray:
    """(N, n) float64 of a JSON number-array field of every message."""
    try:
        return np.array([m[name] for m in stream.messages()], dtype=np.float64).reshape(len(stream.data), -1)
    except (KeyError, ValueError, TypeError) as e:
        raise DatasetError(f"{path}: stream {stream.topic!r}: field {name!r} is missing or ragged ({e})") from None


def _names(stream: _Stream, prefix: str, path: Path) -> list[str]:
    if not stream.data:
        raise DatasetError(f"{path}: stream {stream.topic!r} has no messages")
    return [prefix + n for n in stream.message(0)["name"]]


class _Converter:
    """Builds one feature at a time from the log on the frame clock, in the chosen sync mode."""

    def __init__(self, log: _Log, frame_ns: np.ndarray, sync: str) -> None:
        self.log, self.frame_ns, self.sync = log, frame_ns, sync

    def numeric(self, topic: str, values: Callable[[_Stream], np.ndarray], key: str) -> np.ndarray:
        s = self.log.stream(topic, key)
        v = values(s)
        if self.sync == "interpolate":
            return _interpolate(s, v, self.frame_ns, self.log.path)
        return v[_previous(s, self.frame_ns, self.log.path)]

    def joints(self, topic: str, name: str, key: str) -> np.ndarray:
        return self.numeric(topic, lambda s: _field(s, name, self.log.path), key)

    def tensor(self, topic: str, key: str) -> np.ndarray:
        def values(s: _Stream) -> np.ndarray:
            try:
                return np.stack([tensor_from_message(m) for m in s.messages()])
            except (KeyError, ValueError) as e:
                raise DatasetError(f"{self.log.path}: stream {topic!r}: bad tensor message ({e})") from None

        return self.numeric(topic, values, key)

    def labels(self, name: str, key: str) -> np.ndarray:
        s = self.log.stream(LABELS, key)
        idx = _previous(s, self.frame_ns, self.log.path)  # ints are never interpolated
        messages = s.messages()
        return np.array([int(messages[i][name]) for i in idx], dtype=np.int64)[:, None]

    def image(self, camera: str, key: str) -> np.ndarray:
        s = self.log.stream(CAMERA_PREFIX + camera, key)
        idx = _previous(s, self.frame_ns, self.log.path)  # images are never interpolated
        cache: dict[int, np.ndarray] = {}
        for i in np.unique(idx):
            msg = s.message(int(i))
            if msg.get("format") != "png":
                got = msg.get("format")
                raise DatasetError(f"{self.log.path}: stream {s.topic!r} has image format {got!r}, expected png")
            cache[int(i)] = image_from_png(base64.b64decode(msg["data"]))
        return np.stack([cache[int(i)] for i in idx])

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
    efforts, tactile from the /tactile tensors, images from /camera/<name> PNGs, action =
    [/arm/action | /hand/command], provenance.* from /labels (int64).

    Time synchronisation never uses data stamped after the frame time:
    - "previous": per stream, the latest message with log_time <= the frame time (integer ns); a stream
      with none raises a DatasetError naming it and the time.
    - "interpolate": numeric vectors are evaluated at (frame time - one stream period, from the channel's
      `rate_hz`) by linear interpolation between the messages around that instant; a neighbour stamped
      after the frame time is never used (the earlier one is held). This adds one period of latency to
      every interpolated stream (33 ms for the 30 Hz ones, which "previous" takes exactly at their tick),
      while images and labels still take "previous" at the frame time.
    Returns (frames, metadata): metadata has "session" and "summary" (see `session_metadata`), "fps",
    "sync", "n_frames", "start_s", "end_s", "frame_times_s" (session s), "truncated" (the log was cut off).
    Raises DatasetError for a missing or non-MCAP file, a missing channel, or names differing from the schema.
    """
    if sync not in SYNC_MODES:
        raise DatasetError(f"unknown sync mode {sync!r}; known: {', '.join(SYNC_MODES)}")
    cams = [k.removeprefix(IMAGE_KEY_PREFIX) for k in schema.keys if k.startswith(IMAGE_KEY_PREFIX)]
    wanted = {ARM_STATE, HAND_STATE, ARM_ACTION, HAND_COMMAND, TACTILE_RAW, TACTILE_FORCE, TACTILE_SLIP, LABELS}
    wanted |= {CAMERA_PREFIX + c for c in cams}
    log = _load(path, keep=wanted.__contains__)
    meta = _metadata(log)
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
        if f.key.startswith(IMAGE_KEY_PREFIX):
            frames[f.key] = c.image(f.key.removeprefix(IMAGE_KEY_PREFIX), f.key)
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


# ---------------------------------------------------------------- VR samples


def read_vr_samples(path: Path) -> list[tuple[float, VRSample | None]]:
    """Every recorded VR tick in log order: (session time s, the sample, or None where the loop's watchdog
    found no fresh sample). Pose and buttons come back exactly as recorded (pose [x, y, z, qw, qx, qy, qz])."""
    log = _load(path, keep={VR_STATUS, VR_INPUT, VR_POSE}.__contains__)
    status = log.stream(VR_STATUS, "the VR ticks")
    inputs, poses = log.stream(VR_INPUT, "the VR samples"), log.stream(VR_POSE, "the VR samples")
    fresh = sum(not m["stale"] for m in status.messages())
    if not log.truncated and not len(inputs.data) == len(poses.data) == fresh:
        raise DatasetError(
            f"{path}: {VR_STATUS} has {fresh} fresh ticks but {VR_INPUT} {len(inputs.data)} and {VR_POSE} "
            f"{len(poses.data)} messages"
        )
    out: list[tuple[float, VRSample | None]] = []
    k = 0
    for i, st in enumerate(status.messages()):
        t_ns = int(status.times[i])
        if st["stale"]:
            out.append((t_ns / 1e9, None))
            continue
        if k >= min(len(inputs.data), len(poses.data)):
            break  # a truncated log: its last tick's sample was lost
        if not inputs.times[k] == poses.times[k] == t_ns:
            raise DatasetError(f"{path}: VR sample {k} is stamped {inputs.times[k]} ns ({VR_INPUT}), "
                               f"{poses.times[k]} ns ({VR_POSE}) but its tick {t_ns} ns")  # fmt: skip
        m = inputs.message(k)
        hand = None if m["hand"] is None else np.asarray(m["hand"], dtype=np.float64)
        buttons = Buttons(engage=bool(m["engage"]), release=bool(m["release"]))
        pose = pose_from_message(poses.message(k))
        sample = VRSample(t=float(m["t_sender"]), seq=int(m["seq"]), pose=pose, buttons=buttons, hand=hand)
        out.append((t_ns / 1e9, sample))
        k += 1
    return out


# ---------------------------------------------------------------- CLI


def describe(path: Path) -> str:
    """A human summary of a log: channels (schema, count, time span, rate), metadata records, size."""
    log = _load(path)
    size = Path(path).stat().st_size
    lines = [f"{path}: {size} bytes" + (" (TRUNCATED: the session was not closed)" if log.truncated else "")]
    spans = [s.times for s in log.streams.values() if s.times.size]
    if spans:
        t0, t1 = min(int(t[0]) for t in spans), max(int(t[-1]) for t in spans)
        dur = (t1 - t0) / 1e9
        rate = f", {size / dur:.0f} bytes/s" if dur > 0 else ""
        lines.append(f"session {t0 / 1e9:.3f} .. {t1 / 1e9:.3f} s ({dur:.3f} s){rate}")
    lines.append(f"{'topic':24} {'schema':26} {'count':>7} {'first s':>10} {'last s':>10} {'rate Hz':>8}")
    for topic in sorted(log.streams):
        s = log.streams[topic]
        n = s.times.size
        first = f"{s.times[0] / 1e9:.3f}" if n else "-"
        last = f"{s.times[-1] / 1e9:.3f}" if n else "-"
        rate = f"{(n - 1) / ((s.times[-1] - s.times[0]) / 1e9):.1f}" if n > 1 and s.times[-1] > s.times[0] else "-"
        lines.append(f"{topic:24} {s.schema:26} {n:>7} {first:>10} {last:>10} {rate:>8}")
    for name, rec in log.records.items():
        lines.append(f"metadata {name!r}:")
        lines += [f"  {k} = {v}" for k, v in sorted(rec.items())]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pipeline.data.mcap_convert", description=__doc__)
    p.add_argument("log", type=Path, help="a session log (.mcap) written by SessionRecorder")
    p.add_argument("--info", action="store_true", help="print channels, counts, durations and metadata (the default)")
    args = p.parse_args(argv)
    try:
        print(describe(args.log))
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Reads a session log (MCAP, pipeline/sessionlog/recorder.py) back: its streams, metadata and VR samples.

`python -m pipeline.sessionlog.reader LOG` prints the log's channels, message counts, times and
metadata records. docs/session_logs.md describes the topics; pipeline/data/mcap_convert.py turns a
log into LeRobot frames.
"""

from __future__ import annotations

import argparse
import io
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
from mcap import records as mcap_records
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk

from pipeline.errors import DatasetError
from pipeline.sessionlog.format import EVENTS, SESSION_RECORD, SUMMARY_RECORD, VR_INPUT, VR_POSE, VR_STATUS, pose_from_message
from pipeline.teleop.messages import Buttons, VRSample

# what reading a cut-off (or damaged) record raises: a short read, garbage lengths, compressed data or strings
_UNREADABLE = (EndOfFile, struct.error, zstandard.ZstdError, UnicodeDecodeError, CRCValidationError, McapError, ValueError)
MAGIC = b"\x89MCAP0\r\n"
_RECORDS = {
    Opcode.HEADER: mcap_records.Header, Opcode.FOOTER: mcap_records.Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.CHUNK: Chunk, Opcode.MESSAGE_INDEX: mcap_records.MessageIndex,
    Opcode.CHUNK_INDEX: mcap_records.ChunkIndex, Opcode.ATTACHMENT: mcap_records.Attachment,
    Opcode.ATTACHMENT_INDEX: mcap_records.AttachmentIndex, Opcode.STATISTICS: mcap_records.Statistics,
    Opcode.METADATA: Metadata, Opcode.METADATA_INDEX: mcap_records.MetadataIndex,
    Opcode.SUMMARY_OFFSET: mcap_records.SummaryOffset, Opcode.DATA_END: mcap_records.DataEnd,
}  # fmt: skip


def diagnose(path: Path) -> tuple[str, int, str]:
    """Why a log does not read to its end: ("truncated", offset, why) when it was never closed and is
    cut off inside its last record (a crash: everything before it is good), ("corrupt", offset, why)
    when a complete record is damaged (a CRC mismatch, a record that does not decode, a length that
    runs past a closed file's end), or ("ok", size, "") when every record reads. `offset` is the byte
    where the first bad record starts."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        return "corrupt", 0, "no MCAP magic at the start"
    closed = len(data) >= 2 * len(MAGIC) and data.endswith(MAGIC)
    pos = len(MAGIC)
    while pos < len(data):
        if pos + 9 > len(data):
            return ("corrupt" if closed else "truncated"), pos, "cut off inside a record header"
        opcode, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        if opcode not in _RECORDS:
            return "corrupt", pos, f"unknown record opcode 0x{opcode:02x}"
        end = pos + 9 + length
        if end > len(data):
            return ("corrupt" if closed else "truncated"), pos, f"a {length}-byte record runs past the end of the file"
        try:
            stream = mcap_records.ReadDataStream(io.BytesIO(data[pos + 9 : end]))
            cls = _RECORDS[opcode]
            record = cls.read(stream, length) if cls is Message else cls.read(stream)  # type: ignore[attr-defined]
            if isinstance(record, Chunk):
                breakup_chunk(record, validate_crc=True)
        except Exception as e:  # noqa: BLE001 - any failure to decode a complete record is damage
            return "corrupt", pos, f"{_RECORDS[opcode].__name__} record does not decode ({type(e).__name__}: {e})"
        if opcode == Opcode.FOOTER:
            return "ok", len(data), ""
        pos = end
    return "truncated", pos, "the file ends without a footer: the session was not closed"


@dataclass
class Stream:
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
class SessionLog:
    path: Path
    streams: dict[str, Stream]
    records: dict[str, dict[str, str]]  # metadata records by name
    truncated: bool

    def stream(self, topic: str, needed_for: str) -> Stream:
        if topic not in self.streams:
            raise DatasetError(
                f"{self.path}: session log has no channel {topic!r} (needed for {needed_for}); "
                f"its channels: {', '.join(sorted(self.streams)) or 'none'}"
            )
        return self.streams[topic]


def load_log(path: Path, keep: Callable[[str], bool] = lambda topic: True) -> SessionLog:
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
        except _UNREADABLE as e:
            kind, offset, why = diagnose(path)
            if n_records == 0:
                raise DatasetError(f"{path}: not an MCAP file (empty, cut off before its header, or another kind of file)") from None
            if kind == "corrupt" or kind == "ok":  # "ok": the records decode on their own but not in sequence
                raise DatasetError(
                    f"{path}: corrupt session log: the record at byte {offset} is damaged ({why or type(e).__name__}); "
                    f"this is damage, not a session that was never closed: restore the file from its copy"
                ) from None
            truncated = True  # a crash: keep every whole record before the cut
    streams = {}
    for cid, ch in channels.items():
        rows = messages.get(cid, [])
        times = np.array([t for t, _ in rows], dtype=np.int64)
        order = np.argsort(times, kind="stable")
        streams[ch.topic] = Stream(
            ch.topic, schemas.get(ch.schema_id, ""), dict(ch.metadata), times[order], [rows[i][1] for i in order]
        )
    return SessionLog(path, streams, records, truncated)


def _parse_record(raw: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in raw.items():
        try:
            out[k] = json.loads(v)
        except json.JSONDecodeError:  # a record not written by the recorder: keep its text
            out[k] = v
    return out


def log_metadata(log: SessionLog) -> dict[str, Any]:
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
                    return log_metadata(SessionLog(path, {}, records, truncated=False))
        except (*_UNREADABLE, OSError):
            pass  # no usable footer (a crash, or not an MCAP): read the log linearly below, which says why
    return log_metadata(load_log(path, keep=lambda topic: False))


# ---------------------------------------------------------------- VR samples


def read_vr_samples(path: Path) -> list[tuple[float, VRSample | None]]:
    """Every recorded VR tick in log order: (session time s, the sample, or None where the loop's watchdog
    found no fresh sample). Pose and buttons come back exactly as recorded (pose [x, y, z, qw, qx, qy, qz])."""
    log = load_log(path, keep={VR_STATUS, VR_INPUT, VR_POSE}.__contains__)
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
        buttons = Buttons(engage=bool(m["engage"]), release=bool(m["release"]), handback=bool(m.get("handback", False)))
        pose = pose_from_message(poses.message(k))
        sample = VRSample(t=float(m["t_sender"]), seq=int(m["seq"]), pose=pose, buttons=buttons, hand=hand)
        out.append((t_ns / 1e9, sample))
        k += 1
    return out


def read_events(path: Path) -> list[tuple[float, str]]:
    """(session time s, "takeover" | "handback") for every control change the log recorded, in order
    (none for a log of format 1, which had no /events channel)."""
    log = load_log(path, keep={EVENTS}.__contains__)
    if EVENTS not in log.streams:
        return []
    s = log.streams[EVENTS]
    return [(int(t) / 1e9, m["event"]) for t, m in zip(s.times, s.messages(), strict=True)]


# ---------------------------------------------------------------- CLI


def describe(path: Path) -> str:
    """A human summary of a log: channels (schema, count, time span, rate), metadata records, size."""
    log = load_log(path)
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
    p = argparse.ArgumentParser(prog="python -m pipeline.sessionlog.reader", description=__doc__)
    p.add_argument("log", type=Path, help="a session log (.mcap) written by SessionRecorder")
    args = p.parse_args(argv)
    try:
        print(describe(args.log))
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

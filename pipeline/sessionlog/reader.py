"""Reads a session log (MCAP, pipeline/sessionlog/recorder.py) back: its streams, metadata and VR samples.

Messages are decoded with the protobuf descriptors that the log itself carries, and log times come
back as session time (the log's `log.epoch` subtracted). Only logs of format LOG_FORMAT are read: an
older log gives an error naming its format. `python -m pipeline.sessionlog.reader LOG` prints the
log's channels, message counts, times, bytes and metadata records (of any format).
docs/session_logs.md describes the topics; pipeline/data/mcap_convert.py turns a log into LeRobot frames.
"""

from __future__ import annotations

import argparse
import io
import json
import struct
import sys
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap import records as mcap_records
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream

from pipeline.errors import DatasetError
from pipeline.sessionlog.format import (
    EVENTS,
    LOG_FORMAT,
    SESSION_RECORD,
    SUMMARY_RECORD,
    VR_INPUT,
    VR_POSE,
    epoch_ns,
    pose_from_message,
)
from pipeline.sessionlog.schemas import message_class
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


def _chunk_messages(chunk: Chunk) -> dict[int, tuple[int, int]]:
    """Offset in the uncompressed chunk -> (channel id, log_time) of each message (the chunk's CRC checked)."""
    stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    out = {}
    while stream.count < length:
        at = stream.count
        opcode, size = stream.read1(), stream.read8()
        body = stream.read(size)
        if opcode == Opcode.MESSAGE:
            channel, _, log_time = struct.unpack_from("<HIQ", body)
            out[at] = (channel, log_time)
    return out


def diagnose(path: Path) -> tuple[str, int, str]:
    """Why a log does not read to its end: ("truncated", offset, why) when it was never closed and is
    cut off inside its last record (a crash: everything before it is good), ("corrupt", offset, why)
    when a complete record is damaged (a chunk's CRC, a record that does not decode, a message index
    that does not match its chunk, the summary section's CRC, a length that runs past a closed
    file's end), or ("ok", size, "") when every record reads. `offset` is the byte where the first
    bad record (for the summary's CRC: the summary section) starts."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        return "corrupt", 0, "no MCAP magic at the start"
    closed = len(data) >= 2 * len(MAGIC) and data.endswith(MAGIC)
    pos = len(MAGIC)
    chunk: dict[int, tuple[int, int]] | None = None  # the messages of the last chunk, for its message indexes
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
                chunk = _chunk_messages(record)
        except Exception as e:  # noqa: BLE001 - any failure to decode a complete record is damage
            return "corrupt", pos, f"{_RECORDS[opcode].__name__} record does not decode ({type(e).__name__}: {e})"
        if isinstance(record, mcap_records.MessageIndex):  # no CRC of its own: it must point at its chunk's messages
            wrong = sum(chunk is None or chunk.get(offset) != (record.channel_id, t) for t, offset in record.records)
            if wrong:
                return "corrupt", pos, f"MessageIndex record: {wrong} of its entries match no message of the chunk before it"
        if isinstance(record, mcap_records.Footer):
            covered = data[record.summary_start : pos + 9 + 16]  # the summary up to the footer's summary_crc
            if record.summary_start and record.summary_crc and zlib.crc32(covered) != record.summary_crc:
                return "corrupt", record.summary_start, "the summary section does not match its CRC"
            return "ok", len(data), ""
        pos = end
    return "truncated", pos, "the file ends without a footer: the session was not closed"


@dataclass
class Stream:
    """One channel's messages in log-time order (stable: equal stamps keep their write order)."""

    topic: str
    schema: str
    metadata: dict[str, str]
    times: np.ndarray  # (N,) int64 ns of session time (log_time less the log's epoch)
    data: list[bytes]
    schema_data: bytes = b""  # the schema record's FileDescriptorSet
    source: str = ""  # the log's path, for errors
    _decoded: list[Any] | None = field(default=None, repr=False)

    @property
    def rate_hz(self) -> float:
        """The stream's declared rate (channel metadata), else its median rate; 0 if unknown."""
        if "rate_hz" in self.metadata:
            return float(self.metadata["rate_hz"])
        gaps = np.diff(self.times)
        return 1e9 / float(np.median(gaps)) if gaps.size and np.median(gaps) > 0 else 0.0

    def _parse(self, i: int) -> Any:
        try:
            return message_class(self.schema, self.schema_data).FromString(self.data[i])
        except Exception as e:  # noqa: BLE001 - a bad descriptor set or a message that does not parse
            raise DatasetError(f"{self.source}: stream {self.topic!r} message {i} does not decode as {self.schema} ({e})") from None

    def message(self, i: int) -> Any:
        """Message `i`, decoded (a protobuf message of the channel's schema)."""
        return self.messages()[i] if self._decoded is not None else self._parse(i)

    def messages(self) -> list[Any]:
        if self._decoded is None:
            self._decoded = [self._parse(i) for i in range(len(self.data))]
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


def load_log(path: Path, keep: Callable[[str], bool] = lambda topic: True, check_format: bool = True) -> SessionLog:
    """Read the whole log linearly (so a log cut off by a crash still reads up to its last whole chunk);
    message bytes are kept only for topics where `keep(topic)`. check_format: refuse (DatasetError)
    a log that is not of format LOG_FORMAT, the one this reader decodes."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: no such session log")
    not_mcap = DatasetError(f"{path}: not an MCAP file (empty, cut off before its header, or another kind of file)")
    kind, offset, why = diagnose(path)  # every record, indexes and summary included, before reading any
    if kind == "corrupt" and offset == 0:
        raise not_mcap

    def corrupt(why: str) -> DatasetError:
        return DatasetError(
            f"{path}: corrupt session log: the record at byte {offset} is damaged ({why}); "
            f"this is damage, not a session that was never closed: restore the file from its copy"
        )

    if kind == "corrupt":
        raise corrupt(why)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: dict[int, list[tuple[int, bytes]]] = {}
    records: dict[str, dict[str, str]] = {}
    truncated, n_records = False, 0
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                n_records += 1
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if rec.channel_id in channels and keep(channels[rec.channel_id].topic):
                        messages.setdefault(rec.channel_id, []).append((rec.log_time, rec.data))
                elif isinstance(rec, Metadata):
                    records[rec.name] = dict(rec.metadata)
        except _UNREADABLE as e:
            if n_records == 0:
                raise not_mcap from None
            if kind == "ok":  # the records decode on their own but not in sequence
                raise corrupt(type(e).__name__) from None
            truncated = True  # a crash: keep every whole record before the cut
    session = _parse_record(records.get(SESSION_RECORD, {}))
    if check_format:
        _check_format(path, session)
    try:
        epoch = epoch_ns(session["log.epoch"]) if "log.epoch" in session else 0
    except ValueError as e:
        raise DatasetError(f"{path}: {e}") from None
    streams = {}
    for cid, ch in channels.items():
        rows = messages.get(cid, [])
        times = np.array([t for t, _ in rows], dtype=np.int64) - epoch
        order = np.argsort(times, kind="stable")
        schema = schemas.get(ch.schema_id)
        streams[ch.topic] = Stream(
            ch.topic, schema.name if schema else "", dict(ch.metadata), times[order], [rows[i][1] for i in order],
            schema.data if schema else b"", str(path),
        )  # fmt: skip
    return SessionLog(path, streams, records, truncated)


def _check_format(path: Path, session: dict[str, Any]) -> None:
    if not session:
        raise DatasetError(f"{path}: session log has no {SESSION_RECORD!r} metadata record; was it written by SessionRecorder?")
    fmt = session.get("log.format")
    if fmt != LOG_FORMAT:
        raise DatasetError(
            f"{path}: session log format {fmt}, but this reader reads format {LOG_FORMAT} only (format 3 made the "
            f"messages protobuf and the cameras H.264); record the session again, or read it with a checkout "
            f"from before format {LOG_FORMAT}"
        )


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
    return log_metadata(load_log(path, keep=lambda topic: False, check_format=False))


# ---------------------------------------------------------------- VR samples


def read_vr_samples(path: Path) -> list[tuple[float, VRSample | None]]:
    """Every recorded VR tick in log order: (session time s, the sample, or None where the loop's watchdog
    found no fresh sample). Pose and buttons come back exactly as recorded (pose [x, y, z, qw, qx, qy, qz])."""
    log = load_log(path, keep={VR_INPUT, VR_POSE}.__contains__)
    inputs, poses = log.stream(VR_INPUT, "the VR ticks"), log.stream(VR_POSE, "the VR samples")
    ticks = inputs.messages()
    fresh = sum(not m.stale for m in ticks)
    # a tick's pose is written before its input: a log cut between the two has one pose more
    if not (len(poses.data) == fresh or log.truncated and len(poses.data) == fresh + 1):
        raise DatasetError(f"{path}: {VR_INPUT} has {fresh} fresh ticks but {VR_POSE} {len(poses.data)} messages")
    out: list[tuple[float, VRSample | None]] = []
    k = 0
    for i, m in enumerate(ticks):
        t_ns = int(inputs.times[i])
        if m.stale:
            out.append((t_ns / 1e9, None))
            continue
        if poses.times[k] != t_ns:
            raise DatasetError(f"{path}: VR sample {k} is stamped {t_ns} ns ({VR_INPUT}) but its pose {poses.times[k]} ns ({VR_POSE})")
        hand = np.array(m.hand, dtype=np.float64) if len(m.hand) else None  # empty: no hand tracking
        buttons = Buttons(engage=m.engage, release=m.release, handback=m.handback)
        pose = pose_from_message(poses.message(k))
        out.append((t_ns / 1e9, VRSample(t=m.t_sender, seq=int(m.seq), pose=pose, buttons=buttons, hand=hand)))
        k += 1
    return out


def read_events(path: Path) -> list[tuple[float, str]]:
    """(session time s, "takeover" | "handback") for every control change the log recorded, in order."""
    log = load_log(path, keep={EVENTS}.__contains__)
    s = log.stream(EVENTS, "the session's events")
    return [(int(t) / 1e9, m.event) for t, m in zip(s.times, s.messages(), strict=True)]


# ---------------------------------------------------------------- CLI


MESSAGE_INDEX_BYTES = 16  # per message, uncompressed: its (log_time, offset) entry in the chunk's message index


def channel_bytes(log: SessionLog) -> dict[str, int]:
    """About what each channel costs in the file: its message payloads zstd-compressed on their own
    (as in a chunk, level 3) plus its message index entries. The rest of the file (record headers,
    schemas, indexes, the cost of channels sharing chunks) is the container's."""
    out = {}
    for topic, s in log.streams.items():
        payload = b"".join(s.data)
        out[topic] = (len(zstandard.compress(payload)) if payload else 0) + MESSAGE_INDEX_BYTES * len(s.data)
    return out


def describe(path: Path) -> str:
    """A human summary of a log of any format: channels (schema, count, time span, rate, bytes),
    metadata records, size."""
    log = load_log(path, check_format=False)
    size = Path(path).stat().st_size
    fmt = _parse_record(log.records.get(SESSION_RECORD, {})).get("log.format", "?")
    note = "" if fmt == LOG_FORMAT else f" (this reader decodes format {LOG_FORMAT} only)"
    lines = [f"{path}: {size} bytes, format {fmt}{note}" + (" (TRUNCATED: the session was not closed)" if log.truncated else "")]
    spans = [s.times for s in log.streams.values() if s.times.size]
    if spans:
        t0, t1 = min(int(t[0]) for t in spans), max(int(t[-1]) for t in spans)
        dur = (t1 - t0) / 1e9
        rate = f", {size / dur:.0f} bytes/s" if dur > 0 else ""
        lines.append(f"session {t0 / 1e9:.3f} .. {t1 / 1e9:.3f} s ({dur:.3f} s){rate}")
    cost = channel_bytes(log)
    lines.append(f"{'topic':24} {'schema':26} {'count':>7} {'first s':>10} {'last s':>10} {'rate Hz':>8} {'bytes':>9}")
    for topic in sorted(log.streams):
        s = log.streams[topic]
        n = s.times.size
        first = f"{s.times[0] / 1e9:.3f}" if n else "-"
        last = f"{s.times[-1] / 1e9:.3f}" if n else "-"
        rate = f"{(n - 1) / ((s.times[-1] - s.times[0]) / 1e9):.1f}" if n > 1 and s.times[-1] > s.times[0] else "-"
        lines.append(f"{topic:24} {s.schema:26} {n:>7} {first:>10} {last:>10} {rate:>8} {cost[topic]:>9}")
    lines.append(f"{'(container: headers, schemas, indexes)':70} {size - sum(cost.values()):>9}")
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

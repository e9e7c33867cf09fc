"""Records a teleoperation session as an MCAP log (protobuf messages, zstd chunks) that opens in Foxglove.

Every stream is logged at its native rate: the VR stream and the IK output at 90 Hz, the env state,
actions and labels at the 30 Hz tick. A message's log_time and publish_time are the session's epoch
(an ISO 8601 UTC instant, `log.epoch` in the metadata) plus the session time, in integer
nanoseconds, and its `timestamp` field says the same. Poses are Foxglove's `foxglove.PoseInFrame`
(quaternion x, y, z, w; ours are w, x, y, z), joint states `foxglove.JointStates`, cameras
`foxglove.CompressedVideo` (H.264) or `foxglove.CompressedImage` (JPEG, PNG), the rest the
`dexcopilot.*` schemas (pipeline/sessionlog/schemas.py). The topic table, units and frames are in
docs/session_logs.md; pipeline/data/mcap_convert.py reads logs back into LeRobot frames.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from pipeline.data.schema import Source
from pipeline.sessionlog.format import (
    ARM_ACTION,
    ARM_COMMAND,
    ARM_STATE,
    ARM_TARGET_POSE,
    CAMERA_PREFIX,
    DEFAULT_CHUNK_BYTES,
    EE_COMMAND,
    EE_PERTURBATION,
    EE_POSE,
    EE_TARGET,
    EVENTS,
    HAND_COMMAND,
    HAND_STATE,
    LABELS,
    LOG_FORMAT,
    LOG_KEY_PREFIX,
    OBJECT_POSE,
    SESSION_RECORD,
    SUMMARY_RECORD,
    TACTILE_FORCE,
    TACTILE_RAW,
    TACTILE_SLIP,
    UNIX_EPOCH,
    VR_INPUT,
    VR_POSE,
    encode_metadata,
    epoch_ns,
    float_list,
    joint_states_message,
    pose_message,
    stamp,
    tensor_message,
    time_ns,
)
from pipeline.sessionlog.schemas import (
    ENCODING,
    EVENT_SCHEMA,
    JOINT_COMMAND_SCHEMA,
    JOINT_STATES_SCHEMA,
    LABELS_SCHEMA,
    POSE_SCHEMA,
    TENSOR_SCHEMA,
    VR_INPUT_SCHEMA,
    new_message,
    schema_data,
)
from pipeline.sessionlog.video import ImageEncoder, image_encoder
from pipeline.teleop.messages import VR_RATE_HZ, VRSample

# ---------------------------------------------------------------- the recorder


class SessionRecorder:
    """Writes one session's MCAP log at `path` (replaced if it exists); use as a context manager.

    arm_joints / hand_joints: bare joint names in actuator order (6 / n); fingers: tactile fingertips;
    cameras: the `image_<camera>` keys of the observations (may be empty: no image channels);
    metadata: JSON-able values describing the session (task, operator, seed...), stored in the
    "session" metadata record with the recorder's own `log.*` keys (format, joints, rates, epoch).
    tick_hz: the rate of `tick` (the env control rate); image_codec: "h264" (foxglove.CompressedVideo),
    "jpeg" or "png" (lossless; foxglove.CompressedImage), settings in pipeline/sessionlog/format.py;
    epoch: the ISO 8601 UTC instant of session time 0 (a fixed one makes two runs give the same bytes;
    the default, the Unix epoch, makes log time = session time); chunk_bytes: uncompressed zstd chunk
    size (a crash loses at most the unfinished chunk).
    Times passed to the methods are session seconds, >= 0, non-decreasing per method.
    """

    def __init__(
        self, path: Path, *, arm_joints: Sequence[str], hand_joints: Sequence[str], fingers: Sequence[str],
        cameras: Sequence[str], metadata: dict[str, Any], tick_hz: float = 30.0, image_codec: str = "h264",
        epoch: str = UNIX_EPOCH, chunk_bytes: int = DEFAULT_CHUNK_BYTES,
    ) -> None:  # fmt: skip
        clash = sorted(k for k in metadata if str(k).startswith(LOG_KEY_PREFIX))
        if clash:
            raise ValueError(f"session metadata keys {clash}: the '{LOG_KEY_PREFIX}' prefix is the recorder's own")
        self.path = Path(path)
        self.arm_joints, self.hand_joints = list(arm_joints), list(hand_joints)
        self.fingers, self.cameras = list(fingers), list(cameras)
        self.epoch_ns = epoch_ns(epoch)
        self.image_encoders: dict[str, ImageEncoder] = {cam: image_encoder(image_codec) for cam in self.cameras}
        own = {
            "log.format": LOG_FORMAT, "log.arm_joints": self.arm_joints, "log.hand_joints": self.hand_joints,
            "log.fingers": self.fingers, "log.cameras": self.cameras, "log.vr_rate_hz": VR_RATE_HZ,
            "log.tick_hz": tick_hz, "log.epoch": epoch, "log.image_codec": image_codec,
        }  # fmt: skip
        session = encode_metadata({**metadata, **own})  # before the file exists: bad metadata leaves nothing behind
        self._last_t: dict[str, int] = {}
        self._counts = {"vr": 0, "stale": 0, "arm": 0, "tick": 0, "event": 0}
        self._first_tick: int | None = None
        self._last_tick: int | None = None
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        SIGNALS.open()  # Ctrl-C and SIGTERM wait for whole records until close()
        try:
            with SIGNALS.held():
                self._start(session, chunk_bytes, tick_hz)
        except BaseException:  # no recorder: the file so far (a header, no footer) reads as a cut-off log
            if hasattr(self, "_file"):
                self._file.close()
            SIGNALS.close()
            raise

    # ------------------------------------------------------------ streams
    # Each call builds all its messages before writing any: a bad input never leaves half a tick.

    def vr_sample(self, t: float, sample: VRSample | None) -> None:
        """One 90 Hz VR tick: the sample on /vr/pose and /vr/input, or (None: the watchdog found no fresh
        sample) a /vr/input message with stale set and nothing else: /vr/input has one message per tick."""
        ns = self._time("vr", t)
        msgs = [(VR_INPUT, new_message(VR_INPUT_SCHEMA, timestamp=stamp(ns), stale=True))]
        if sample is not None:
            hand = [] if sample.hand is None else np.asarray(sample.hand, dtype=np.float64).reshape(-1).tolist()
            msgs = [
                (VR_POSE, pose_message(ns, "vr", sample.pose)),
                (VR_INPUT, new_message(
                    VR_INPUT_SCHEMA, timestamp=stamp(ns), seq=int(sample.seq), t_sender=float(sample.t),
                    engage=bool(sample.buttons.engage), release=bool(sample.buttons.release),
                    handback=bool(sample.buttons.handback), hand=hand,
                )),
            ]  # fmt: skip
        self._write("vr", ns, msgs)
        self._counts["stale"] += sample is None

    def arm_command(self, t: float, q: np.ndarray, target_pose: np.ndarray | None, engaged: bool) -> None:
        """One 90 Hz IK output: q (6,) rad joint targets; target_pose (7,) [x, y, z, qw, qx, qy, qz] the
        mapped hand target in the world (m), None when there is none (then nothing on /arm/target_pose)."""
        ns = self._time("arm", t)
        position = float_list(q, len(self.arm_joints), "arm_command q")
        command = new_message(JOINT_COMMAND_SCHEMA, timestamp=stamp(ns), name=self.arm_joints, position=position,
                              engaged=bool(engaged))  # fmt: skip
        msgs = [(ARM_COMMAND, command)]
        if target_pose is not None:
            msgs.append((ARM_TARGET_POSE, pose_message(ns, "world", target_pose)))
        self._write("arm", ns, msgs)

    def tick(
        self, t: float, obs: dict[str, np.ndarray], action_arm: np.ndarray, action_hand: np.ndarray,
        arm_source: int, hand_source: int, intervention: bool, ee_target: np.ndarray | None = None,
        perturbation: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        """One 30 Hz tick: the env observation (arm mode: arm_qpos, hand_qpos, hand_effort, ee_pose,
        ee_command, object_pose, tactile_raw/force/slip, image_<camera>), the arm (6,) and hand (n,) joint
        targets issued at this tick (rad), who produced them (`Source` codes; intervention: operator took
        over), the hand pose the arm commands drive toward (None: a joint-space command; the measured
        pose is logged, as the dataset records it) and the DART offset of the executed target (None: zeros)."""
        ns = self._time("tick", t)
        labels = new_message(LABELS_SCHEMA, timestamp=stamp(ns), arm_source=int(Source.parse(arm_source)),
                             hand_source=int(Source.parse(hand_source)), intervention=bool(intervention))  # fmt: skip
        n_arm, n_hand, ts = len(self.arm_joints), len(self.hand_joints), stamp(ns)
        raw = np.asarray(obs["tactile_raw"])
        if raw.ndim != 4 or raw.shape[0] != len(self.fingers):
            raise ValueError(f"tactile_raw: expected ({len(self.fingers)}, rows, cols, 3), got shape {raw.shape}")
        missing = [f"image_{c}" for c in self.cameras if f"image_{c}" not in obs]
        if missing:
            raise ValueError(f"tick at t={t}: obs has no {missing} (recording cameras {self.cameras}: render them)")
        arm, hand = self.arm_joints, self.hand_joints
        msgs = [
            (ARM_STATE, joint_states_message(ns, arm, float_list(obs["arm_qpos"], n_arm, "arm_qpos"), None)),
            (HAND_STATE, joint_states_message(ns, hand, float_list(obs["hand_qpos"], n_hand, "hand_qpos"),
                                              float_list(obs["hand_effort"], n_hand, "hand_effort"))),
            (HAND_COMMAND, new_message(JOINT_COMMAND_SCHEMA, timestamp=ts, name=hand,
                                       position=float_list(action_hand, n_hand, "action_hand"))),
            (ARM_ACTION, new_message(JOINT_COMMAND_SCHEMA, timestamp=ts, name=arm,
                                     position=float_list(action_arm, n_arm, "action_arm"))),
            (EE_POSE, pose_message(ns, "world", obs["ee_pose"])),
            (EE_COMMAND, pose_message(ns, "world", obs["ee_command"])),
            (EE_TARGET, pose_message(ns, "world", obs["ee_pose"] if ee_target is None else ee_target)),
            (EE_PERTURBATION, tensor_message(ns, np.zeros(6, np.float32) if perturbation is None else np.asarray(perturbation, dtype=np.float32))),
            (OBJECT_POSE, pose_message(ns, "world", obs["object_pose"])),
            (TACTILE_RAW, tensor_message(ns, raw)),
            (TACTILE_FORCE, tensor_message(ns, obs["tactile_force"])),
            (TACTILE_SLIP, tensor_message(ns, obs["tactile_slip"])),
        ]  # fmt: skip
        # an H.264 stream has state: every image is checked before any encoder takes its frame
        images = {cam: enc.check(obs[f"image_{cam}"]) for cam, enc in self.image_encoders.items()}
        for cam, enc in self.image_encoders.items():
            data = enc.encode(images[cam])
            msgs.append((CAMERA_PREFIX + cam, new_message(enc.schema, timestamp=ts, frame_id=cam, format=enc.format, data=data)))
        msgs.append((LABELS, labels))  # last: a tick is complete once its labels are in
        with SIGNALS.held():  # a tick's messages and its count go in together
            self._write("tick", ns, msgs)
            self._first_tick = ns if self._first_tick is None else self._first_tick
            self._last_tick = ns

    def event(self, t: float, name: str) -> None:
        """Control of the arm changed hands at tick time `t`: "takeover" or "handback" (on /events)."""
        if name not in ("takeover", "handback"):
            raise ValueError(f"unknown session event {name!r}; known: takeover, handback")
        ns = self._time("event", t)
        self._write("event", ns, [(EVENTS, new_message(EVENT_SCHEMA, timestamp=stamp(ns), event=name))])

    # ------------------------------------------------------------ closing

    def close(self, summary: dict[str, Any] | None = None) -> None:
        """Write the "summary" metadata record (`summary` plus the recorder's counts) and finish the file.
        A second call does nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            first, last = self._first_tick, self._last_tick
            own = {
                "log.n_ticks": self._counts["tick"], "log.n_vr_ticks": self._counts["vr"],
                "log.n_stale": self._counts["stale"], "log.n_arm_commands": self._counts["arm"],
                "log.n_events": self._counts["event"],
                "log.duration_s": 0.0 if first is None or last is None else (last - first) / 1e9,
            }  # fmt: skip
            # lenient: a summary value JSON cannot hold must not cost the whole session's log
            record = encode_metadata({**(summary or {}), **own}, strict=False)
            with SIGNALS.held():
                self._writer.add_metadata(SUMMARY_RECORD, record)
                self._writer.finish()
        finally:
            self._file.close()
            SIGNALS.close()

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        # a session that died still gets a readable log; the summary says why it ended
        self.close(None if exc is None else {"log.error": f"{type(exc).__name__}: {exc}"})

    # ------------------------------------------------------------ internals

    def _start(self, session: dict[str, str], chunk_bytes: int, tick_hz: float) -> None:
        """Open the file and write the header, the schemas and channels, and the session record."""
        self._file = open(self.path, "wb")  # closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"dexcopilot-session-log/{LOG_FORMAT}")
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        vr, tick = VR_RATE_HZ, tick_hz
        self._channel(VR_POSE, POSE_SCHEMA, vr, frame_id="vr", unit="m")
        self._channel(VR_INPUT, VR_INPUT_SCHEMA, vr, unit="s (t_sender), rad (hand)")
        self._channel(ARM_COMMAND, JOINT_COMMAND_SCHEMA, vr, unit="rad")
        self._channel(ARM_TARGET_POSE, POSE_SCHEMA, vr, frame_id="world", unit="m")
        self._channel(ARM_STATE, JOINT_STATES_SCHEMA, tick, unit="rad")
        self._channel(HAND_STATE, JOINT_STATES_SCHEMA, tick, unit="rad, N m")
        self._channel(HAND_COMMAND, JOINT_COMMAND_SCHEMA, tick, unit="rad")
        self._channel(ARM_ACTION, JOINT_COMMAND_SCHEMA, tick, unit="rad")
        self._channel(EE_POSE, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(EE_COMMAND, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(EE_TARGET, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(EE_PERTURBATION, TENSOR_SCHEMA, tick, unit="m, rad", axes="dx,dy,dz,rx,ry,rz")
        self._channel(OBJECT_POSE, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(TACTILE_RAW, TENSOR_SCHEMA, tick, unit="N", axes="finger,row,col,component")
        self._channel(TACTILE_FORCE, TENSOR_SCHEMA, tick, unit="N", axes="finger,axis")
        self._channel(TACTILE_SLIP, TENSOR_SCHEMA, tick, unit="m/s", axes="finger")
        for cam, enc in self.image_encoders.items():
            self._channel(CAMERA_PREFIX + cam, enc.schema, tick, frame_id=cam, unit="rgb", encoder=enc.describe())
        self._channel(LABELS, LABELS_SCHEMA, tick, unit="Source code")
        self._channel(EVENTS, EVENT_SCHEMA, 0.0)
        self._writer.add_metadata(SESSION_RECORD, session)

    def _channel(self, topic: str, schema: str, rate_hz: float, **meta: str) -> None:
        if schema not in self._schema_ids:  # registered when first used: a log holds only the schemas it needs
            self._schema_ids[schema] = self._writer.register_schema(schema, ENCODING, schema_data()[schema])
        info = {"rate_hz": repr(float(rate_hz)), **meta}
        self._channels[topic] = self._writer.register_channel(topic, ENCODING, self._schema_ids[schema], info)
        self._seq[topic] = 0

    def _time(self, stream: str, t: float) -> int:
        """Session time `t` -> the log's clock: epoch + session time, integer ns."""
        if self._closed:
            raise ValueError(f"{self.path}: the session log is closed")
        ns = self.epoch_ns + time_ns(t)
        if ns < self._last_t.get(stream, 0):
            raise ValueError(f"{stream} time went back to {t} s (last {(self._last_t[stream] - self.epoch_ns) / 1e9} s)")
        return ns

    def _write(self, stream: str, ns: int, msgs: list[tuple[str, Any]]) -> None:
        data = [(topic, msg.SerializeToString()) for topic, msg in msgs]
        with SIGNALS.held():  # a chunk half-written by an interrupted writer is a damaged log
            for topic, payload in data:
                self._put(topic, ns, payload)
            self._last_t[stream] = ns
            self._counts[stream] += 1

    def _put(self, topic: str, ns: int, data: bytes) -> None:
        seq = self._seq[topic]
        self._seq[topic] = seq + 1
        self._writer.add_message(self._channels[topic], log_time=ns, data=data, publish_time=ns, sequence=seq)


HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SignalGate:
    """Ctrl-C and SIGTERM wait while a `held()` block runs: one that arrives meanwhile goes, once the
    outermost block is done, to the handler it would have met (KeyboardInterrupt, a program's own
    handler, or the default action). The MCAP writer is Python: a KeyboardInterrupt between a chunk's
    header and its data leaves a log no reader opens.

    The gate's handler stands in for the program's while at least one recorder is open (`open` /
    `close`, counted), so a held block costs a counter, not a handler swap. What it stands in for is
    read when a recorder opens and the gate's handler is not the one installed (the first recorder, or
    a program that set its own handler meanwhile): a handler is never forwarded to from memory of an
    earlier recorder. A signal the process ignores (SIG_IGN: a job started in the background by a
    non-interactive shell, `nohup`) stays ignored; the gate never installs itself for it. Signals are
    handled in the main thread only: elsewhere (a Dask worker's task thread) the gate does nothing."""

    def __init__(self) -> None:
        self.users = self.depth = 0
        self.pending: tuple[int, Any] | None = None
        self.saved: dict[int, Any] = {}

    def open(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for s in HELD_SIGNALS:
            current = signal.getsignal(s)
            if current == self._handle:
                continue
            if current == signal.SIG_IGN:
                self.saved.pop(s, None)  # ignored: nothing to hold, nothing to forward
                continue
            self.saved[s] = current
            signal.signal(s, self._handle)
        self.users += 1

    def close(self) -> None:
        if threading.current_thread() is not threading.main_thread() or self.users == 0:
            return
        self.users -= 1
        if self.users == 0:
            for s, handler in self.saved.items():
                if signal.getsignal(s) == self._handle:  # not replaced meanwhile by the program
                    signal.signal(s, handler)
            self.saved = {}

    @contextmanager
    def held(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if self.depth == 0 and self.pending is not None:
                signum, frame = self.pending
                self.pending = None
                self._deliver(signum, frame)

    def _handle(self, signum: int, frame: Any) -> None:
        if self.depth:
            self.pending = self.pending or (signum, frame)
        else:
            self._deliver(signum, frame)

    def _deliver(self, signum: int, frame: Any) -> None:
        handler = self.saved.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, frame)
        elif handler == signal.SIG_DFL:
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)


SIGNALS = SignalGate()  # the process's gate, shared by every recorder

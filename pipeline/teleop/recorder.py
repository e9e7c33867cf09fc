"""Records a teleoperation session as an MCAP log (JSON messages, zstd chunks) that opens in Foxglove.

Every stream is logged at its native rate: the VR stream and the IK output at 90 Hz, the env state,
actions and labels at the 30 Hz tick. A message's log_time and publish_time are the session time in
integer nanoseconds, `int(round(t * 1e9))`, and its `timestamp` field says the same as {sec, nsec}.
Poses use Foxglove's `foxglove.PoseInFrame` (quaternion x, y, z, w; ours are w, x, y, z), camera
images `foxglove.CompressedImage` (PNG: lossless), the rest the `dexcopilot.*` schemas below.
The topic table, units and frames are in docs/session_logs.md; pipeline/data/mcap_convert.py reads
logs back into LeRobot frames and VR samples.
"""

from __future__ import annotations

import base64
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer
from PIL import Image

from pipeline.data.episodes import json_default
from pipeline.data.schema import Source
from pipeline.teleop.messages import VR_RATE_HZ, VRSample

LOG_FORMAT = 1  # bump when a topic, schema or field of the log changes
LOG_KEY_PREFIX = "log."  # metadata keys the recorder writes itself; callers may not use them
SESSION_RECORD = "session"
SUMMARY_RECORD = "summary"
DEFAULT_CHUNK_BYTES = 1 << 20  # uncompressed chunk size: what a crash can lose at most

VR_POSE = "/vr/pose"
VR_INPUT = "/vr/input"
VR_STATUS = "/vr/status"
ARM_COMMAND = "/arm/command"
ARM_TARGET_POSE = "/arm/target_pose"
ARM_STATE = "/arm/joint_states"
HAND_STATE = "/hand/joint_states"
HAND_COMMAND = "/hand/command"
ARM_ACTION = "/arm/action"
EE_POSE = "/ee/pose"
OBJECT_POSE = "/object/pose"
TACTILE_RAW = "/tactile/raw"
TACTILE_FORCE = "/tactile/resultant"
TACTILE_SLIP = "/tactile/slip"
LABELS = "/labels"
CAMERA_PREFIX = "/camera/"

POSE_SCHEMA = "foxglove.PoseInFrame"
IMAGE_SCHEMA = "foxglove.CompressedImage"
VR_INPUT_SCHEMA = "dexcopilot.VRInput"
VR_STATUS_SCHEMA = "dexcopilot.VRStatus"
JOINT_COMMAND_SCHEMA = "dexcopilot.JointCommand"
JOINT_STATE_SCHEMA = "dexcopilot.JointState"
TENSOR_SCHEMA = "dexcopilot.Tensor"
LABELS_SCHEMA = "dexcopilot.Labels"

# ---------------------------------------------------------------- JSON schemas

_TIME = {
    "type": "object", "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}  # fmt: skip
_NUMBERS = {"type": "array", "items": {"type": "number"}}
_NAMES = {"type": "array", "items": {"type": "string"}}


def _xyz(title: str, axes: str) -> dict[str, Any]:
    props = {a: {"type": "number"} for a in axes}
    return {"title": title, "type": "object", "properties": props, "required": list(axes)}


def _object(title: str, description: str, properties: dict[str, Any], required: Sequence[str]) -> dict[str, Any]:
    return {
        "title": title, "description": description, "type": "object", "properties": properties,
        "required": list(required),
    }  # fmt: skip


# Foxglove's own JSON schemas (foxglove-sdk schemas/jsonschema), less their optional lineage fields.
SCHEMAS: dict[str, dict[str, Any]] = {
    POSE_SCHEMA: _object(
        POSE_SCHEMA, "A timestamped pose for an object or reference frame in 3D space",
        {
            "timestamp": _TIME, "frame_id": {"type": "string"},
            "pose": _object(
                "foxglove.Pose", "Pose in 3D space",
                {"position": _xyz("foxglove.Vector3", "xyz"), "orientation": _xyz("foxglove.Quaternion", "xyzw")},
                ["position", "orientation"],
            ),
        },
        ["timestamp", "frame_id", "pose"],
    ),
    IMAGE_SCHEMA: _object(
        IMAGE_SCHEMA, "A compressed image",
        {
            "timestamp": _TIME, "frame_id": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"}, "format": {"type": "string"},
        },
        ["timestamp", "frame_id", "data", "format"],
    ),
    VR_INPUT_SCHEMA: _object(
        VR_INPUT_SCHEMA, "VR controller buttons and hand tracking of one sample (its pose is on /vr/pose)",
        {
            "timestamp": _TIME, "seq": {"type": "integer"}, "t_sender": {"type": "number"},
            "engage": {"type": "boolean"}, "release": {"type": "boolean"},
            "hand": {"type": ["array", "null"], "items": {"type": "number"}},
        },
        ["timestamp", "seq", "t_sender", "engage", "release", "hand"],
    ),
    VR_STATUS_SCHEMA: _object(
        VR_STATUS_SCHEMA, "One per VR tick: stale is true when no fresh sample arrived (the arm holds)",
        {"timestamp": _TIME, "stale": {"type": "boolean"}}, ["timestamp", "stale"],
    ),
    JOINT_COMMAND_SCHEMA: _object(
        JOINT_COMMAND_SCHEMA, "Joint position targets, rad; engaged (arm IK only): the clutch was held",
        {"timestamp": _TIME, "name": _NAMES, "position": _NUMBERS, "engaged": {"type": "boolean"}},
        ["timestamp", "name", "position"],
    ),
    JOINT_STATE_SCHEMA: _object(
        JOINT_STATE_SCHEMA, "Joint positions (rad) and actuator efforts (N m; empty where not measured)",
        {"timestamp": _TIME, "name": _NAMES, "position": _NUMBERS, "effort": _NUMBERS},
        ["timestamp", "name", "position", "effort"],
    ),
    TENSOR_SCHEMA: _object(
        TENSOR_SCHEMA, "An n-d array: data is base64 of its little-endian bytes in C order",
        {
            "timestamp": _TIME, "shape": {"type": "array", "items": {"type": "integer"}},
            "dtype": {"type": "string", "enum": ["float32"]}, "data": {"type": "string", "contentEncoding": "base64"},
        },
        ["timestamp", "shape", "dtype", "data"],
    ),
    LABELS_SCHEMA: _object(
        LABELS_SCHEMA, "Who produced this tick's arm and hand actions (pipeline.data.schema.Source codes)",
        {
            "timestamp": _TIME, "arm_source": {"type": "integer"}, "hand_source": {"type": "integer"},
            "intervention": {"type": "boolean"},
        },
        ["timestamp", "arm_source", "hand_source", "intervention"],
    ),
}  # fmt: skip


# ---------------------------------------------------------------- message helpers


def time_ns(t: float) -> int:
    """Session time `t` (s, >= 0) -> integer nanoseconds, the log's clock."""
    ns = int(round(t * 1e9))
    if ns < 0:
        raise ValueError(f"session time must be >= 0 s, got {t}")
    return ns


def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def pose_message(ns: int, frame_id: str, pose: np.ndarray) -> dict[str, Any]:
    """A foxglove.PoseInFrame from our (7,) [x, y, z, qw, qx, qy, qz] pose (m; Foxglove wants x, y, z, w)."""
    p = np.asarray(pose, dtype=np.float64).reshape(7).tolist()
    return {
        "timestamp": stamp(ns), "frame_id": frame_id,
        "pose": {
            "position": {"x": p[0], "y": p[1], "z": p[2]},
            "orientation": {"x": p[4], "y": p[5], "z": p[6], "w": p[3]},  # ours: w first; Foxglove's: w last
        },
    }  # fmt: skip


def pose_from_message(msg: Mapping[str, Any]) -> np.ndarray:
    """(7,) float64 [x, y, z, qw, qx, qy, qz] from a foxglove.PoseInFrame message (inverse of pose_message)."""
    p, q = msg["pose"]["position"], msg["pose"]["orientation"]
    return np.array([p["x"], p["y"], p["z"], q["w"], q["x"], q["y"], q["z"]], dtype=np.float64)


def tensor_message(ns: int, a: np.ndarray) -> dict[str, Any]:
    """A dexcopilot.Tensor: float32, little-endian, C order, base64 (exact round trip)."""
    a = np.ascontiguousarray(a, dtype="<f4")
    data = base64.b64encode(a.tobytes()).decode()
    return {"timestamp": stamp(ns), "shape": list(a.shape), "dtype": "float32", "data": data}


def tensor_from_message(msg: Mapping[str, Any]) -> np.ndarray:
    if msg["dtype"] != "float32":
        raise ValueError(f"dexcopilot.Tensor dtype {msg['dtype']!r} is not float32")
    return np.frombuffer(base64.b64decode(msg["data"]), dtype="<f4").reshape(msg["shape"]).astype(np.float32)


def png_bytes(image: np.ndarray, level: int) -> bytes:
    """(H, W, 3) uint8 RGB -> PNG bytes (zlib `level` 0-9: speed against size; always lossless)."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), "RGB").save(buf, format="PNG", compress_level=level)
    return buf.getvalue()


def image_from_png(data: bytes) -> np.ndarray:
    """PNG bytes -> (H, W, 3) uint8 RGB."""
    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"), dtype=np.uint8)


def encode_metadata(values: Mapping[str, Any], strict: bool = True) -> dict[str, str]:
    """MCAP metadata is str -> str: every value is stored as its JSON text (numpy values allowed).
    strict=False stores a value JSON cannot hold as the JSON string of its repr instead of raising."""
    out = {}
    for k, v in values.items():
        try:
            out[str(k)] = json.dumps(v, default=json_default, sort_keys=True)
        except (TypeError, ValueError):
            if strict:
                raise TypeError(f"metadata {k!r}: {v!r} is not JSON serialisable") from None
            out[str(k)] = json.dumps(repr(v))
    return out


def _dumps(msg: Mapping[str, Any]) -> bytes:
    return json.dumps(msg, separators=(",", ":")).encode()


def _floats(a: np.ndarray, n: int, what: str) -> list[float]:
    v = np.asarray(a, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got shape {np.shape(a)}")
    return v.tolist()


# ---------------------------------------------------------------- the recorder


class SessionRecorder:
    """Writes one session's MCAP log at `path` (replaced if it exists); use as a context manager.

    arm_joints / hand_joints: bare joint names in actuator order (6 / n); fingers: tactile fingertips;
    cameras: the `image_<camera>` keys of the observations (may be empty: no image channels);
    metadata: JSON-able values describing the session (task, operator, seed...), stored in the
    "session" metadata record with the recorder's own `log.*` keys (format, joints, rates).
    tick_hz: the rate of `tick` (the env control rate); png_level: zlib level of the camera PNGs;
    chunk_bytes: uncompressed zstd chunk size (a crash loses at most the unfinished chunk).
    Times passed to the methods are session seconds, >= 0, non-decreasing per method.
    """

    def __init__(
        self, path: Path, *, arm_joints: Sequence[str], hand_joints: Sequence[str], fingers: Sequence[str],
        cameras: Sequence[str], metadata: dict[str, Any], tick_hz: float = 30.0, png_level: int = 1,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES,
    ) -> None:  # fmt: skip
        clash = sorted(k for k in metadata if str(k).startswith(LOG_KEY_PREFIX))
        if clash:
            raise ValueError(f"session metadata keys {clash}: the '{LOG_KEY_PREFIX}' prefix is the recorder's own")
        self.path = Path(path)
        self.arm_joints, self.hand_joints = list(arm_joints), list(hand_joints)
        self.fingers, self.cameras = list(fingers), list(cameras)
        own = {
            "log.format": LOG_FORMAT, "log.arm_joints": self.arm_joints, "log.hand_joints": self.hand_joints,
            "log.fingers": self.fingers, "log.cameras": self.cameras, "log.vr_rate_hz": VR_RATE_HZ,
            "log.tick_hz": tick_hz,
        }  # fmt: skip
        session = encode_metadata({**metadata, **own})  # before the file exists: bad metadata leaves nothing behind
        self.png_level = png_level
        self._last_t: dict[str, int] = {}
        self._counts = {"vr": 0, "stale": 0, "arm": 0, "tick": 0}
        self._first_tick: int | None = None
        self._last_tick: int | None = None
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"dexcopilot-session-log/{LOG_FORMAT}")
        self._schema_ids = {
            name: self._writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
            for name, schema in SCHEMAS.items()
        }
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        vr, tick = VR_RATE_HZ, tick_hz
        self._channel(VR_POSE, POSE_SCHEMA, vr, frame_id="vr", unit="m")
        self._channel(VR_INPUT, VR_INPUT_SCHEMA, vr, unit="s (t_sender), rad (hand)")
        self._channel(VR_STATUS, VR_STATUS_SCHEMA, vr)
        self._channel(ARM_COMMAND, JOINT_COMMAND_SCHEMA, vr, unit="rad")
        self._channel(ARM_TARGET_POSE, POSE_SCHEMA, vr, frame_id="world", unit="m")
        self._channel(ARM_STATE, JOINT_STATE_SCHEMA, tick, unit="rad")
        self._channel(HAND_STATE, JOINT_STATE_SCHEMA, tick, unit="rad, N m")
        self._channel(HAND_COMMAND, JOINT_COMMAND_SCHEMA, tick, unit="rad")
        self._channel(ARM_ACTION, JOINT_COMMAND_SCHEMA, tick, unit="rad")
        self._channel(EE_POSE, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(OBJECT_POSE, POSE_SCHEMA, tick, frame_id="world", unit="m")
        self._channel(TACTILE_RAW, TENSOR_SCHEMA, tick, unit="N", axes="finger,row,col,component")
        self._channel(TACTILE_FORCE, TENSOR_SCHEMA, tick, unit="N", axes="finger,axis")
        self._channel(TACTILE_SLIP, TENSOR_SCHEMA, tick, unit="m/s", axes="finger")
        for cam in self.cameras:
            self._channel(CAMERA_PREFIX + cam, IMAGE_SCHEMA, tick, frame_id=cam, unit="rgb")
        self._channel(LABELS, LABELS_SCHEMA, tick, unit="Source code")
        self._writer.add_metadata(SESSION_RECORD, session)

    # ------------------------------------------------------------ streams
    # Each call builds all its messages before writing any: a bad input never leaves half a tick.

    def vr_sample(self, t: float, sample: VRSample | None) -> None:
        """One 90 Hz VR tick: the sample on /vr/pose and /vr/input, or (None: the watchdog found no fresh
        sample) only a stale marker; /vr/status gets one message per tick either way."""
        ns = self._time("vr", t)
        msgs = [(VR_STATUS, {"timestamp": stamp(ns), "stale": sample is None})]
        if sample is not None:
            hand = None if sample.hand is None else np.asarray(sample.hand, dtype=np.float64).reshape(-1).tolist()
            msgs += [
                (VR_POSE, pose_message(ns, "vr", sample.pose)),
                (VR_INPUT, {
                    "timestamp": stamp(ns), "seq": int(sample.seq), "t_sender": float(sample.t),
                    "engage": bool(sample.buttons.engage), "release": bool(sample.buttons.release), "hand": hand,
                }),
            ]  # fmt: skip
        self._write("vr", ns, msgs)
        self._counts["stale"] += sample is None

    def arm_command(self, t: float, q: np.ndarray, target_pose: np.ndarray | None, engaged: bool) -> None:
        """One 90 Hz IK output: q (6,) rad joint targets; target_pose (7,) [x, y, z, qw, qx, qy, qz] the
        mapped hand target in the world (m), None when there is none (then nothing on /arm/target_pose)."""
        ns = self._time("arm", t)
        position = _floats(q, len(self.arm_joints), "arm_command q")
        command = {"timestamp": stamp(ns), "name": self.arm_joints, "position": position, "engaged": bool(engaged)}
        msgs = [(ARM_COMMAND, command)]
        if target_pose is not None:
            msgs.append((ARM_TARGET_POSE, pose_message(ns, "world", target_pose)))
        self._write("arm", ns, msgs)

    def tick(
        self, t: float, obs: dict[str, np.ndarray], action_arm: np.ndarray, action_hand: np.ndarray,
        arm_source: int, hand_source: int, intervention: bool,
    ) -> None:  # fmt: skip
        """One 30 Hz tick: the env observation (arm mode: arm_qpos, hand_qpos, hand_effort, ee_pose,
        object_pose, tactile_raw/force/slip, image_<camera>), the arm (6,) and hand (n,) joint targets
        issued at this tick (rad), and who produced them (`Source` codes; intervention: operator took over)."""
        ns = self._time("tick", t)
        labels = {"arm_source": int(Source.parse(arm_source)), "hand_source": int(Source.parse(hand_source)),
                  "intervention": bool(intervention)}  # fmt: skip
        n_arm, n_hand, ts = len(self.arm_joints), len(self.hand_joints), stamp(ns)
        raw = np.asarray(obs["tactile_raw"])
        if raw.ndim != 4 or raw.shape[0] != len(self.fingers):
            raise ValueError(f"tactile_raw: expected ({len(self.fingers)}, rows, cols, 3), got shape {raw.shape}")
        missing = [f"image_{c}" for c in self.cameras if f"image_{c}" not in obs]
        if missing:
            raise ValueError(f"tick at t={t}: obs has no {missing} (recording cameras {self.cameras}: render them)")
        arm, hand = self.arm_joints, self.hand_joints
        msgs = [
            (ARM_STATE, {
                "timestamp": ts, "name": arm, "position": _floats(obs["arm_qpos"], n_arm, "arm_qpos"), "effort": [],
            }),
            (HAND_STATE, {
                "timestamp": ts, "name": hand, "position": _floats(obs["hand_qpos"], n_hand, "hand_qpos"),
                "effort": _floats(obs["hand_effort"], n_hand, "hand_effort"),
            }),
            (HAND_COMMAND, {"timestamp": ts, "name": hand, "position": _floats(action_hand, n_hand, "action_hand")}),
            (ARM_ACTION, {"timestamp": ts, "name": arm, "position": _floats(action_arm, n_arm, "action_arm")}),
            (EE_POSE, pose_message(ns, "world", obs["ee_pose"])),
            (OBJECT_POSE, pose_message(ns, "world", obs["object_pose"])),
            (TACTILE_RAW, tensor_message(ns, raw)),
            (TACTILE_FORCE, tensor_message(ns, obs["tactile_force"])),
            (TACTILE_SLIP, tensor_message(ns, obs["tactile_slip"])),
        ]  # fmt: skip
        for cam in self.cameras:
            data = base64.b64encode(png_bytes(obs[f"image_{cam}"], self.png_level)).decode()
            msgs.append((CAMERA_PREFIX + cam, {"timestamp": ts, "frame_id": cam, "format": "png", "data": data}))
        msgs.append((LABELS, {"timestamp": ts, **labels}))  # last: a tick is complete once its labels are in
        self._write("tick", ns, msgs)
        self._first_tick = ns if self._first_tick is None else self._first_tick
        self._last_tick = ns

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
                "log.duration_s": 0.0 if first is None or last is None else (last - first) / 1e9,
            }  # fmt: skip
            # lenient: a summary value JSON cannot hold must not cost the whole session's log
            self._writer.add_metadata(SUMMARY_RECORD, encode_metadata({**(summary or {}), **own}, strict=False))
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        # a session that died still gets a readable log; the summary says why it ended
        self.close(None if exc is None else {"log.error": f"{type(exc).__name__}: {exc}"})

    # ------------------------------------------------------------ internals

    def _channel(self, topic: str, schema: str, rate_hz: float, **meta: str) -> None:
        info = {"rate_hz": repr(float(rate_hz)), **meta}
        self._channels[topic] = self._writer.register_channel(topic, "json", self._schema_ids[schema], info)
        self._seq[topic] = 0

    def _time(self, stream: str, t: float) -> int:
        if self._closed:
            raise ValueError(f"{self.path}: the session log is closed")
        ns = time_ns(t)
        if ns < self._last_t.get(stream, 0):
            raise ValueError(f"{stream} time went back to {t} s (last {self._last_t[stream] / 1e9} s)")
        return ns

    def _write(self, stream: str, ns: int, msgs: list[tuple[str, dict[str, Any]]]) -> None:
        for topic, msg in msgs:
            self._put(topic, ns, msg)
        self._last_t[stream] = ns
        self._counts[stream] += 1

    def _put(self, topic: str, ns: int, msg: Mapping[str, Any]) -> None:
        seq = self._seq[topic]
        self._seq[topic] = seq + 1
        self._writer.add_message(self._channels[topic], log_time=ns, data=_dumps(msg), publish_time=ns, sequence=seq)

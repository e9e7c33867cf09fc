"""The session log format: topic names, message schemas (Foxglove's where one fits, else
`dexcopilot.*` JSON schemas) and the message codecs, shared by the recorder (pipeline/teleop/recorder.py)
and the reader (pipeline/data/mcap_convert.py). The topic table is in docs/session_logs.md.
"""

from __future__ import annotations

import base64
import io
import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from PIL import Image

from pipeline.artifacts import json_default

LOG_FORMAT = 2  # bump when a topic, schema or field of the log changes (2: /events, handback)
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
EVENTS = "/events"
CAMERA_PREFIX = "/camera/"

POSE_SCHEMA = "foxglove.PoseInFrame"
IMAGE_SCHEMA = "foxglove.CompressedImage"
VR_INPUT_SCHEMA = "dexcopilot.VRInput"
VR_STATUS_SCHEMA = "dexcopilot.VRStatus"
JOINT_COMMAND_SCHEMA = "dexcopilot.JointCommand"
JOINT_STATE_SCHEMA = "dexcopilot.JointState"
TENSOR_SCHEMA = "dexcopilot.Tensor"
LABELS_SCHEMA = "dexcopilot.Labels"
EVENT_SCHEMA = "dexcopilot.Event"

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
            "engage": {"type": "boolean"}, "release": {"type": "boolean"}, "handback": {"type": "boolean"},
            "hand": {"type": ["array", "null"], "items": {"type": "number"}},
        },
        ["timestamp", "seq", "t_sender", "engage", "release", "handback", "hand"],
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
    EVENT_SCHEMA: _object(
        EVENT_SCHEMA, "Control of the arm changed hands: takeover (the operator took over from a policy) or handback",
        {"timestamp": _TIME, "event": {"type": "string", "enum": ["takeover", "handback"]}}, ["timestamp", "event"],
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


def message_bytes(msg: Mapping[str, Any]) -> bytes:
    return json.dumps(msg, separators=(",", ":")).encode()


def float_list(a: np.ndarray, n: int, what: str) -> list[float]:
    v = np.asarray(a, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got shape {np.shape(a)}")
    return v.tolist()

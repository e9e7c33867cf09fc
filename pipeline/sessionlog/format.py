"""The session log format (3): topics, the clock (an epoch plus session time), the camera codec
settings and their PSNR bound, and the message builders and parsers that the recorder
(pipeline/sessionlog/recorder.py) and the reader (pipeline/sessionlog/reader.py) share. The schemas
are in schemas.py, the camera codecs in video.py, the topic table in docs/session_logs.md.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from datetime import datetime, timedelta, timezone
from typing import Any

import numpy as np

from pipeline.artifacts import json_default
from pipeline.sessionlog.schemas import JOINT_STATES_SCHEMA, POSE_SCHEMA, TENSOR_SCHEMA, new_message

# 2: /events, handback; 3: protobuf with Foxglove's schemas, H.264 cameras, sparse tensors, log time = epoch + session time
LOG_FORMAT = 3
LOG_KEY_PREFIX = "log."  # metadata keys the recorder writes itself; callers may not use them
SESSION_RECORD = "session"
SUMMARY_RECORD = "summary"
DEFAULT_CHUNK_BYTES = 1 << 18  # uncompressed chunk size: what a crash can lose at most (~1.5 s of a session)

VR_POSE = "/vr/pose"
VR_INPUT = "/vr/input"
ARM_COMMAND = "/arm/command"
ARM_TARGET_POSE = "/arm/target_pose"
ARM_STATE = "/arm/joint_states"
HAND_STATE = "/hand/joint_states"
HAND_COMMAND = "/hand/command"
ARM_ACTION = "/arm/action"
EE_POSE = "/ee/pose"
EE_COMMAND = "/ee/command"  # the hand pose the arm's joint targets give (forward kinematics), per tick
EE_TARGET = "/arm/ee_target"  # the hand pose the tick's arm commands drive toward (the measured pose when none)
EE_PERTURBATION = "/arm/ee_perturbation"  # DART: the executed target's offset from it, per tick (zeros: none)
OBJECT_POSE = "/object/pose"
TACTILE_RAW = "/tactile/raw"
TACTILE_FORCE = "/tactile/resultant"
TACTILE_SLIP = "/tactile/slip"
LABELS = "/labels"
EVENTS = "/events"
CAMERA_PREFIX = "/camera/"

# ---------------------------------------------------------------- cameras
IMAGE_CODECS = ("h264", "jpeg", "png")  # the recorder's `image_codec`: h264 by default, png is lossless
H264_CRF = 22  # x264 constant quality (lower: better and bigger; 20: +16 % bytes); see IMAGE_PSNR_BOUND_DB
H264_PRESET = "slow"  # ~1.5 ms a 96 x 128 frame; 5 % smaller than "medium" at the same quality
H264_KEYFRAME_INTERVAL = 300  # frames (10 s at 30 Hz): a seek decodes at most this many (5 % smaller than 4 s)
JPEG_QUALITY = 90
PNG_LEVEL = 1  # zlib level: speed over size (PNG is the lossless option)
# Every H.264 camera frame decodes to within this PSNR of the rendered image (RGB, dB); check_roundtrip
# (pipeline/data/mcap_convert.py) holds every converted session to it. On the 96 x 128 renders of one
# shared-autonomy session per arm_train object (20 sessions, 16.9k frames) at H264_CRF 22 the worst
# frame was 31.2 dB (a red mug filling the wrist camera), 0.1 % of frames below 32.8, median 36.0
# (benchmarks/session_logs.py measures its sessions the same way); sa_demos' 200 sessions (~180k frames)
# held two frames of a red mug under full teleoperation's closing fingers at 29.6 and 30.0 dB. The
# worst frames are chroma-bound: 4:2:0 alone takes such a frame to ~32 dB, and CRF 20 gains only 0.4 dB.
# The bound leaves 0.6 dB below the worst frame seen; a broken decode reads 10-15 dB. JPEG
# (JPEG_QUALITY, 4:4:4) stays above it; PNG is exact.
IMAGE_PSNR_BOUND_DB = 29.0

# ---------------------------------------------------------------- the clock
UNIX_EPOCH = "1970-01-01T00:00:00Z"  # the recorder's default epoch: log time = session time


def epoch_ns(text: str) -> int:
    """An ISO 8601 UTC instant ("2025-11-01T00:00:00Z") -> integer ns since 1970-01-01 UTC."""
    try:
        when: datetime | None = datetime.fromisoformat(text)
    except (TypeError, ValueError):
        when = None
    if when is None or when.utcoffset() != timedelta(0):
        raise ValueError(f"log epoch {text!r}: expected an ISO 8601 UTC time such as 2025-11-01T00:00:00Z")
    d = when - datetime(1970, 1, 1, tzinfo=timezone.utc)
    ns = (d.days * 86_400 + d.seconds) * 1_000_000_000 + d.microseconds * 1_000
    if ns < 0:
        raise ValueError(f"log epoch {text!r} is before 1970-01-01T00:00:00Z")
    return ns


def utc_now() -> str:
    """The wall clock as an ISO 8601 UTC instant, to the millisecond (a live session's epoch)."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def time_ns(t: float) -> int:
    """Session time `t` (s, >= 0) -> integer nanoseconds of session time."""
    ns = int(round(t * 1e9))
    if ns < 0:
        raise ValueError(f"session time must be >= 0 s, got {t}")
    return ns


def stamp(ns: int) -> dict[str, int]:
    """A google.protobuf.Timestamp's fields for `ns` nanoseconds since 1970 (epoch + session time)."""
    return {"seconds": ns // 1_000_000_000, "nanos": ns % 1_000_000_000}


# ---------------------------------------------------------------- messages


def pose_message(ns: int, frame_id: str, pose: np.ndarray) -> Any:
    """A foxglove.PoseInFrame from our (7,) [x, y, z, qw, qx, qy, qz] pose (m; Foxglove wants x, y, z, w)."""
    p = np.asarray(pose, dtype=np.float64).reshape(7).tolist()
    return new_message(
        POSE_SCHEMA, timestamp=stamp(ns), frame_id=frame_id,
        pose={"position": {"x": p[0], "y": p[1], "z": p[2]},
              "orientation": {"x": p[4], "y": p[5], "z": p[6], "w": p[3]}},  # ours: w first; Foxglove's: w last
    )  # fmt: skip


def pose_from_message(msg: Any) -> np.ndarray:
    """(7,) float64 [x, y, z, qw, qx, qy, qz] from a foxglove.PoseInFrame message (inverse of pose_message)."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z], dtype=np.float64)


def joint_states_message(ns: int, names: Sequence[str], position: Sequence[float], effort: Sequence[float] | None) -> Any:
    """A foxglove.JointStates: one joint per name (rad; effort N m, left unset where not measured)."""
    if effort is None:
        joints = [{"name": n, "position": p} for n, p in zip(names, position, strict=True)]
    else:
        joints = [{"name": n, "position": p, "effort": e} for n, p, e in zip(names, position, effort, strict=True)]
    return new_message(JOINT_STATES_SCHEMA, timestamp=stamp(ns), joints=joints)


def tensor_message(ns: int, a: np.ndarray) -> Any:
    """A dexcopilot.Tensor: float32, stored sparsely and exactly. `nonzero` is one bit per element (C
    order, numpy.packbits order) set where the element's bits are not all zero (so -0.0 is kept);
    `data` holds those elements' little-endian bytes as byte planes: every element's first byte, then
    every element's second byte... (the exponent bytes sit together and compress)."""
    a = np.ascontiguousarray(a, dtype="<f4")
    bits = a.view("<u4").reshape(-1)
    nz = bits != 0
    data = bits[nz].view(np.uint8).reshape(-1, 4).T.tobytes()
    return new_message(TENSOR_SCHEMA, timestamp=stamp(ns), shape=list(a.shape), dtype="float32",
                       nonzero=np.packbits(nz).tobytes(), data=data)  # fmt: skip


def tensor_from_message(msg: Any) -> np.ndarray:
    """The float32 array of a dexcopilot.Tensor (inverse of tensor_message); ValueError if inconsistent."""
    if msg.dtype != "float32":
        raise ValueError(f"dexcopilot.Tensor dtype {msg.dtype!r} is not float32")
    shape = tuple(int(n) for n in msg.shape)
    n = int(np.prod(shape))
    if len(msg.nonzero) != (n + 7) // 8:
        raise ValueError(f"dexcopilot.Tensor of shape {shape}: {len(msg.nonzero)} mask bytes, expected {(n + 7) // 8}")
    nz = np.unpackbits(np.frombuffer(msg.nonzero, np.uint8), count=n).astype(bool)
    k = int(nz.sum())
    if len(msg.data) != 4 * k:
        raise ValueError(f"dexcopilot.Tensor: {k} nonzero elements but {len(msg.data)} data bytes")
    bits = np.zeros(n, dtype="<u4")
    bits[nz] = np.frombuffer(msg.data, np.uint8).reshape(4, k).T.copy().view("<u4").reshape(k)
    return bits.view("<f4").reshape(shape).astype(np.float32)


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


def float_list(a: np.ndarray, n: int, what: str) -> list[float]:
    v = np.asarray(a, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got shape {np.shape(a)}")
    return v.tolist()

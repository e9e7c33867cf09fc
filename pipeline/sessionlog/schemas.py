"""The protobuf schemas of a session log: Foxglove's official ones (from foxglove-sdk) and the project's own.

Every channel is protobuf. A schema record carries a FileDescriptorSet (the schema's .proto files with
their imports), as Foxglove and the MCAP spec expect. Foxglove's messages come from
`foxglove.messages.<Name>.get_schema()`; the `dexcopilot.*` messages, for which Foxglove has no
schema, are built below as one file, dexcopilot/session_log.proto. Messages are encoded and decoded
with google.protobuf classes made from those descriptors (the reader uses the descriptors stored in
the log itself). foxglove-sdk's own `encode()` is not used: it drops a -0.0 float (proto3 default),
so a pose would not read back bit for bit; upb keeps it and is otherwise byte-identical.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

POSE_SCHEMA = "foxglove.PoseInFrame"
JOINT_STATES_SCHEMA = "foxglove.JointStates"
VIDEO_SCHEMA = "foxglove.CompressedVideo"  # camera streams in H.264
IMAGE_SCHEMA = "foxglove.CompressedImage"  # camera streams in JPEG or PNG
VR_INPUT_SCHEMA = "dexcopilot.VRInput"
JOINT_COMMAND_SCHEMA = "dexcopilot.JointCommand"
TENSOR_SCHEMA = "dexcopilot.Tensor"
LABELS_SCHEMA = "dexcopilot.Labels"
EVENT_SCHEMA = "dexcopilot.Event"

ENCODING = "protobuf"  # schema encoding and message encoding of every channel
_F = descriptor_pb2.FieldDescriptorProto
_TIMESTAMP = ".google.protobuf.Timestamp"

# message -> [(field, type, repeated)]; field numbers follow the order. A type starting with "." is a message.
_DEXCOPILOT: dict[str, list[tuple[str, Any, bool]]] = {
    "VRInput": [  # one per VR tick: a fresh sample's buttons and hand tracking (its pose is on /vr/pose), or stale
        ("timestamp", _TIMESTAMP, False), ("stale", _F.TYPE_BOOL, False),  # stale: no fresh sample, the arm held
        ("seq", _F.TYPE_INT64, False), ("t_sender", _F.TYPE_DOUBLE, False),
        ("engage", _F.TYPE_BOOL, False), ("release", _F.TYPE_BOOL, False), ("handback", _F.TYPE_BOOL, False),
        ("hand", _F.TYPE_DOUBLE, True),  # rad; empty: the sample had no hand tracking
    ],
    "JointCommand": [  # joint position targets, rad
        ("timestamp", _TIMESTAMP, False), ("name", _F.TYPE_STRING, True), ("position", _F.TYPE_DOUBLE, True),
        ("engaged", _F.TYPE_BOOL, False),  # arm IK only: the clutch was held
    ],
    "Tensor": [  # float32 n-d array; see format.tensor_message for the sparse, byte-shuffled data
        ("timestamp", _TIMESTAMP, False), ("shape", _F.TYPE_UINT32, True), ("dtype", _F.TYPE_STRING, False),
        ("nonzero", _F.TYPE_BYTES, False), ("data", _F.TYPE_BYTES, False),
    ],
    "Labels": [  # who produced the tick's actions (pipeline.data.schema.Source codes)
        ("timestamp", _TIMESTAMP, False), ("arm_source", _F.TYPE_INT32, False), ("hand_source", _F.TYPE_INT32, False),
        ("intervention", _F.TYPE_BOOL, False),
    ],
    "Event": [("timestamp", _TIMESTAMP, False), ("event", _F.TYPE_STRING, False)],  # takeover | handback
}  # fmt: skip
_OPTIONAL = {("JointCommand", "engaged")}  # proto3 `optional`: absent (not false) on the hand and action streams


def _dexcopilot_file() -> descriptor_pb2.FileDescriptorProto:
    f = descriptor_pb2.FileDescriptorProto(
        name="dexcopilot/session_log.proto", package="dexcopilot", syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"],
    )  # fmt: skip
    for name, fields in _DEXCOPILOT.items():
        m = f.message_type.add(name=name)
        for number, (field, kind, repeated) in enumerate(fields, start=1):
            fd = m.field.add(name=field, number=number, json_name=field)
            fd.label = _F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL
            if isinstance(kind, str):
                fd.type, fd.type_name = _F.TYPE_MESSAGE, kind
            else:
                fd.type = kind
            if (name, field) in _OPTIONAL:  # proto3 optional = a synthetic oneof of one field
                fd.proto3_optional = True
                fd.oneof_index = len(m.oneof_decl)
                m.oneof_decl.add(name=f"_{field}")
    return f


def _foxglove(name: str) -> bytes:
    import foxglove.messages  # the SDK's native module: imported only when a log is written

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        schema = getattr(foxglove.messages, name.removeprefix("foxglove.")).get_schema()
    if schema.name != name or schema.encoding != ENCODING:
        raise RuntimeError(f"foxglove-sdk's {name} schema is {schema.name!r} in {schema.encoding!r}, expected protobuf")
    return bytes(schema.data)


@functools.cache
def schema_data() -> dict[str, bytes]:
    """Schema name -> its FileDescriptorSet (serialised): what the recorder writes in the log's schema records."""
    own = descriptor_pb2.FileDescriptorSet()
    own.file.add().ParseFromString(timestamp_pb2.DESCRIPTOR.serialized_pb)
    own.file.append(_dexcopilot_file())
    own_bytes = own.SerializeToString(deterministic=True)
    out = {name: _foxglove(name) for name in (POSE_SCHEMA, JOINT_STATES_SCHEMA, VIDEO_SCHEMA, IMAGE_SCHEMA)}
    out |= {name: own_bytes for name in (VR_INPUT_SCHEMA, JOINT_COMMAND_SCHEMA, TENSOR_SCHEMA, LABELS_SCHEMA, EVENT_SCHEMA)}
    return out


@functools.lru_cache(maxsize=64)
def message_class(name: str, data: bytes) -> type:
    """The protobuf message class `name` from a FileDescriptorSet `data` (a log's schema record, or
    `schema_data()[name]`). Raises ValueError if `data` does not parse or does not define `name`."""
    try:
        files = descriptor_pb2.FileDescriptorSet.FromString(data).file
        pool = descriptor_pool.DescriptorPool()  # one pool per schema record: records may repeat a file
        for f in files:
            pool.Add(f)
        return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    except Exception as e:  # noqa: BLE001 - protobuf raises several kinds for a bad descriptor set
        raise ValueError(f"schema {name!r}: not a protobuf FileDescriptorSet defining it ({type(e).__name__}: {e})") from None


def new_message(schema: str, /, **fields: Any) -> Any:
    """A message of the recorder's schema `schema` (nested messages may be given as dicts)."""
    return message_class(schema, schema_data()[schema])(**fields)

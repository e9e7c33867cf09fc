"""Session log size benchmark -> reports/bench/session_logs.json (+ session_logs.metrics.json).

Runs `--sessions` sessions of the teleop_demo plan, half shared autonomy and half full teleoperation
(the first objects of each: the same operators in both; seeded, cameras rendered, the stage's own
code path: pipeline/rollout/pick_place.run_pick_place) once each. Every recorder call goes to
four writers at once, so all formats record the very same session: the legacy format 2 (JSON
messages, PNG images in base64: `LegacyRecorder` below, frozen from the format-2 recorder) and
format 3 (protobuf) with H.264 (the default), JPEG and PNG cameras. Reported: bytes per session
and per second of session, the legacy / H.264 ratio (goal >= 10), per-channel byte shares, the
recorder's time per tick and the camera encoder's time per frame, the PSNR of H.264 and JPEG
frames against the rendered ones (the lossless PNG log; min / median), and that every format-3
log converts back to the same non-image frames.

    python -m benchmarks.session_logs [--sessions 6] [--catalog data/objects/catalog.parquet]
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer
from PIL import Image

import pipeline  # noqa: F401, I001  (sets MUJOCO_GL before mujoco is first imported)
from benchmarks.probe import machine_info, machine_probe_us
from pipeline.artifacts import wall_time_s, write_report
from pipeline.data.mcap_convert import session_frames
from pipeline.data.recording import arm_hand_schema_for
from pipeline.data.schema import Source
from pipeline.errors import exit_on_error
from pipeline.params import load_params
from pipeline.paths import BENCH_SESSION_LOGS, CATALOG
from pipeline.rollout.pick_place import plan_pick_place, run_pick_place
from pipeline.sessionlog.format import CAMERA_PREFIX, IMAGE_PSNR_BOUND_DB, encode_metadata, float_list
from pipeline.sessionlog.reader import channel_bytes, load_log
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sessionlog.video import decode_images, psnr
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import load_catalog
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.messages import VR_RATE_HZ, VRSample

BENCH = BENCH_SESSION_LOGS
FORMATS = ("legacy", "h264", "jpeg", "png")  # legacy = format 2; the others: format 3 with that camera codec
TARGET_RATIO = 10.0
HEADLINE = ("ratio_legacy_over_h264", "image_psnr_db.h264.min")

# ---------------------------------------------------------------- the legacy format (2), frozen


def _legacy_schemas() -> dict[str, dict[str, Any]]:
    """Format 2's JSON schemas (foxglove-sdk's jsonschema ones and the dexcopilot.* ones), as it wrote them."""
    time_ = {"type": "object", "title": "time", "properties": {
        "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}  # fmt: skip
    numbers, names = {"type": "array", "items": {"type": "number"}}, {"type": "array", "items": {"type": "string"}}

    def xyz(title: str, axes: str) -> dict[str, Any]:
        return {"title": title, "type": "object", "properties": {a: {"type": "number"} for a in axes}, "required": list(axes)}

    def obj(title: str, description: str, properties: dict[str, Any], required: Sequence[str]) -> dict[str, Any]:
        return {"title": title, "description": description, "type": "object", "properties": properties, "required": list(required)}

    b64 = {"type": "string", "contentEncoding": "base64"}
    return {
        "foxglove.PoseInFrame": obj("foxglove.PoseInFrame", "A timestamped pose for an object or reference frame in 3D space", {
            "timestamp": time_, "frame_id": {"type": "string"},
            "pose": obj("foxglove.Pose", "Pose in 3D space", {"position": xyz("foxglove.Vector3", "xyz"),
                        "orientation": xyz("foxglove.Quaternion", "xyzw")}, ["position", "orientation"])},
            ["timestamp", "frame_id", "pose"]),
        "foxglove.CompressedImage": obj("foxglove.CompressedImage", "A compressed image", {
            "timestamp": time_, "frame_id": {"type": "string"}, "data": b64, "format": {"type": "string"}},
            ["timestamp", "frame_id", "data", "format"]),
        "dexcopilot.VRInput": obj("dexcopilot.VRInput", "VR controller buttons and hand tracking of one sample (its pose is on /vr/pose)", {
            "timestamp": time_, "seq": {"type": "integer"}, "t_sender": {"type": "number"}, "engage": {"type": "boolean"},
            "release": {"type": "boolean"}, "handback": {"type": "boolean"}, "hand": {"type": ["array", "null"], "items": {"type": "number"}}},
            ["timestamp", "seq", "t_sender", "engage", "release", "handback", "hand"]),
        "dexcopilot.VRStatus": obj("dexcopilot.VRStatus", "One per VR tick: stale is true when no fresh sample arrived (the arm holds)",
                                   {"timestamp": time_, "stale": {"type": "boolean"}}, ["timestamp", "stale"]),
        "dexcopilot.JointCommand": obj("dexcopilot.JointCommand", "Joint position targets, rad; engaged (arm IK only): the clutch was held",
                                       {"timestamp": time_, "name": names, "position": numbers, "engaged": {"type": "boolean"}},
                                       ["timestamp", "name", "position"]),
        "dexcopilot.JointState": obj("dexcopilot.JointState", "Joint positions (rad) and actuator efforts (N m; empty where not measured)",
                                     {"timestamp": time_, "name": names, "position": numbers, "effort": numbers},
                                     ["timestamp", "name", "position", "effort"]),
        "dexcopilot.Tensor": obj("dexcopilot.Tensor", "An n-d array: data is base64 of its little-endian bytes in C order", {
            "timestamp": time_, "shape": {"type": "array", "items": {"type": "integer"}},
            "dtype": {"type": "string", "enum": ["float32"]}, "data": b64}, ["timestamp", "shape", "dtype", "data"]),
        "dexcopilot.Labels": obj("dexcopilot.Labels", "Who produced this tick's arm and hand actions (pipeline.data.schema.Source codes)", {
            "timestamp": time_, "arm_source": {"type": "integer"}, "hand_source": {"type": "integer"}, "intervention": {"type": "boolean"}},
            ["timestamp", "arm_source", "hand_source", "intervention"]),
        "dexcopilot.Event": obj("dexcopilot.Event", "Control of the arm changed hands: takeover (the operator took over from a policy) or handback",
                                {"timestamp": time_, "event": {"type": "string", "enum": ["takeover", "handback"]}}, ["timestamp", "event"]),
    }  # fmt: skip


class LegacyRecorder:
    """The format-2 recorder as it was (JSON messages, PNG level 1 in base64, log time = session time):
    the baseline of the A/B. Same calls as SessionRecorder; `image_s` is its time spent in PNG."""

    def __init__(self, path: Path, *, arm_joints: Sequence[str], hand_joints: Sequence[str], fingers: Sequence[str],
                 cameras: Sequence[str], metadata: dict[str, Any], epoch: str = "", tick_hz: float = 30.0) -> None:  # fmt: skip
        self.arm, self.hand, self.fingers, self.cameras = list(arm_joints), list(hand_joints), list(fingers), list(cameras)
        own = {"log.format": 2, "log.arm_joints": self.arm, "log.hand_joints": self.hand, "log.fingers": self.fingers,
               "log.cameras": self.cameras, "log.vr_rate_hz": VR_RATE_HZ, "log.tick_hz": tick_hz}  # fmt: skip
        session = encode_metadata({**metadata, **own})
        self.image_s, self.n_images, self._closed = 0.0, 0, False
        self._counts = {"vr": 0, "stale": 0, "arm": 0, "tick": 0, "event": 0}
        self._first: int | None = None
        self._last: int | None = None
        self._file = open(path, "wb")
        self._w = Writer(self._file, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="dexcopilot-session-log/2")
        ids = {name: self._w.register_schema(name, "jsonschema", json.dumps(s).encode()) for name, s in _legacy_schemas().items()}
        self._ch: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        vr, tick = VR_RATE_HZ, tick_hz
        pose, cmd, state, tensor = "foxglove.PoseInFrame", "dexcopilot.JointCommand", "dexcopilot.JointState", "dexcopilot.Tensor"
        channels = [
            ("/vr/pose", pose, vr, {"frame_id": "vr", "unit": "m"}), ("/vr/input", "dexcopilot.VRInput", vr, {"unit": "s (t_sender), rad (hand)"}),
            ("/vr/status", "dexcopilot.VRStatus", vr, {}), ("/arm/command", cmd, vr, {"unit": "rad"}),
            ("/arm/target_pose", pose, vr, {"frame_id": "world", "unit": "m"}), ("/arm/joint_states", state, tick, {"unit": "rad"}),
            ("/hand/joint_states", state, tick, {"unit": "rad, N m"}), ("/hand/command", cmd, tick, {"unit": "rad"}),
            ("/arm/action", cmd, tick, {"unit": "rad"}), ("/ee/pose", pose, tick, {"frame_id": "world", "unit": "m"}),
            ("/object/pose", pose, tick, {"frame_id": "world", "unit": "m"}),
            ("/tactile/raw", tensor, tick, {"unit": "N", "axes": "finger,row,col,component"}),
            ("/tactile/resultant", tensor, tick, {"unit": "N", "axes": "finger,axis"}),
            ("/tactile/slip", tensor, tick, {"unit": "m/s", "axes": "finger"}),
            *[(CAMERA_PREFIX + c, "foxglove.CompressedImage", tick, {"frame_id": c, "unit": "rgb"}) for c in self.cameras],
            ("/labels", "dexcopilot.Labels", tick, {"unit": "Source code"}), ("/events", "dexcopilot.Event", 0.0, {}),
        ]  # fmt: skip
        for topic, schema, rate, meta in channels:
            self._ch[topic] = self._w.register_channel(topic, "json", ids[schema], {"rate_hz": repr(float(rate)), **meta})
            self._seq[topic] = 0
        self._w.add_metadata("session", session)

    @staticmethod
    def _stamp(ns: int) -> dict[str, int]:
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    def _pose(self, ns: int, frame: str, pose: np.ndarray) -> dict[str, Any]:
        p = np.asarray(pose, dtype=np.float64).reshape(7).tolist()
        return {"timestamp": self._stamp(ns), "frame_id": frame, "pose": {"position": {"x": p[0], "y": p[1], "z": p[2]},
                "orientation": {"x": p[4], "y": p[5], "z": p[6], "w": p[3]}}}  # fmt: skip

    def _tensor(self, ns: int, a: np.ndarray) -> dict[str, Any]:
        a = np.ascontiguousarray(a, dtype="<f4")
        return {"timestamp": self._stamp(ns), "shape": list(a.shape), "dtype": "float32", "data": base64.b64encode(a.tobytes()).decode()}

    def _write(self, stream: str, ns: int, msgs: list[tuple[str, dict[str, Any]]]) -> None:
        for topic, msg in msgs:
            seq, self._seq[topic] = self._seq[topic], self._seq[topic] + 1
            self._w.add_message(self._ch[topic], log_time=ns, data=json.dumps(msg, separators=(",", ":")).encode(), publish_time=ns, sequence=seq)
        self._counts[stream] += 1

    def vr_sample(self, t: float, sample: VRSample | None) -> None:
        ns, msgs = int(round(t * 1e9)), []
        msgs.append(("/vr/status", {"timestamp": self._stamp(ns), "stale": sample is None}))
        if sample is not None:
            hand = None if sample.hand is None else np.asarray(sample.hand, dtype=np.float64).reshape(-1).tolist()
            b = sample.buttons
            msgs += [("/vr/pose", self._pose(ns, "vr", sample.pose)),
                     ("/vr/input", {"timestamp": self._stamp(ns), "seq": int(sample.seq), "t_sender": float(sample.t), "engage": bool(b.engage),
                                    "release": bool(b.release), "handback": bool(b.handback), "hand": hand})]  # fmt: skip
        self._write("vr", ns, msgs)
        self._counts["stale"] += sample is None

    def arm_command(self, t: float, q: np.ndarray, target_pose: np.ndarray | None, engaged: bool) -> None:
        ns = int(round(t * 1e9))
        msgs = [("/arm/command", {"timestamp": self._stamp(ns), "name": self.arm, "position": float_list(q, 6, "q"), "engaged": bool(engaged)})]
        if target_pose is not None:
            msgs.append(("/arm/target_pose", self._pose(ns, "world", target_pose)))
        self._write("arm", ns, msgs)

    def tick(self, t: float, obs: dict[str, np.ndarray], action_arm: np.ndarray, action_hand: np.ndarray,
             arm_source: int, hand_source: int, intervention: bool, ee_target: np.ndarray | None = None,
             perturbation: np.ndarray | None = None) -> None:  # fmt: skip
        ns, na, nh = int(round(t * 1e9)), len(self.arm), len(self.hand)  # the legacy format has no hand target nor DART perturbation
        ts = self._stamp(ns)
        msgs = [
            ("/arm/joint_states", {"timestamp": ts, "name": self.arm, "position": float_list(obs["arm_qpos"], na, "q"), "effort": []}),
            ("/hand/joint_states", {"timestamp": ts, "name": self.hand, "position": float_list(obs["hand_qpos"], nh, "q"),
                                    "effort": float_list(obs["hand_effort"], nh, "effort")}),
            ("/hand/command", {"timestamp": ts, "name": self.hand, "position": float_list(action_hand, nh, "hand")}),
            ("/arm/action", {"timestamp": ts, "name": self.arm, "position": float_list(action_arm, na, "arm")}),
            ("/ee/pose", self._pose(ns, "world", obs["ee_pose"])), ("/object/pose", self._pose(ns, "world", obs["object_pose"])),
            ("/tactile/raw", self._tensor(ns, obs["tactile_raw"])), ("/tactile/resultant", self._tensor(ns, obs["tactile_force"])),
            ("/tactile/slip", self._tensor(ns, obs["tactile_slip"])),
        ]  # fmt: skip
        for cam in self.cameras:
            t0 = time.perf_counter()
            buf = io.BytesIO()
            Image.fromarray(np.ascontiguousarray(obs[f"image_{cam}"], dtype=np.uint8), "RGB").save(buf, format="PNG", compress_level=1)
            data = base64.b64encode(buf.getvalue()).decode()
            self.image_s += time.perf_counter() - t0
            self.n_images += 1
            msgs.append((CAMERA_PREFIX + cam, {"timestamp": ts, "frame_id": cam, "format": "png", "data": data}))
        labels = {"arm_source": int(Source.parse(arm_source)), "hand_source": int(Source.parse(hand_source)), "intervention": bool(intervention)}
        msgs.append(("/labels", {"timestamp": ts, **labels}))
        self._write("tick", ns, msgs)
        self._first = ns if self._first is None else self._first
        self._last = ns

    def event(self, t: float, name: str) -> None:
        ns = int(round(t * 1e9))
        self._write("event", ns, [("/events", {"timestamp": self._stamp(ns), "event": name})])

    def close(self, summary: dict[str, Any] | None = None) -> None:
        if self._closed:
            return
        self._closed = True
        c, first, last = self._counts, self._first, self._last
        own = {"log.n_ticks": c["tick"], "log.n_vr_ticks": c["vr"], "log.n_stale": c["stale"], "log.n_arm_commands": c["arm"],
               "log.n_events": c["event"], "log.duration_s": 0.0 if first is None or last is None else (last - first) / 1e9}  # fmt: skip
        self._w.add_metadata("summary", encode_metadata({**(summary or {}), **own}, strict=False))
        self._w.finish()
        self._file.close()


# ---------------------------------------------------------------- every format at once


class _TimedEncoder:
    """An image encoder that adds up the time it spends encoding."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.schema, self.format, self.seconds, self.frames = inner, inner.schema, inner.format, 0.0, 0

    def describe(self) -> str:
        return self.inner.describe()

    def check(self, image: np.ndarray) -> np.ndarray:
        return self.inner.check(image)

    def encode(self, image: np.ndarray) -> bytes:
        t0 = time.perf_counter()
        data = self.inner.encode(image)
        self.seconds += time.perf_counter() - t0
        self.frames += 1
        return data


class TeeRecorder:
    """What run_pick_place records with: each call goes to one recorder per format (FORMATS), each
    writing `<stem>.<format>.mcap` beside `path`, each timed on its own."""

    def __init__(self, path: Path, **kw: Any) -> None:
        path = Path(path)
        self.paths = {f: path.with_name(f"{path.stem}.{f}.mcap") for f in FORMATS}
        self.recorders: dict[str, Any] = {"legacy": LegacyRecorder(self.paths["legacy"], **kw)}
        for f in FORMATS[1:]:
            rec = SessionRecorder(self.paths[f], image_codec=f, **kw)
            rec.image_encoders = {cam: _TimedEncoder(enc) for cam, enc in rec.image_encoders.items()}
            self.recorders[f] = rec
        self.seconds = dict.fromkeys(FORMATS, 0.0)
        self.ticks = 0

    def _each(self, method: str, *args: Any) -> None:
        for f, rec in self.recorders.items():
            t0 = time.perf_counter()
            getattr(rec, method)(*args)
            self.seconds[f] += time.perf_counter() - t0

    def vr_sample(self, *args: Any) -> None:
        self._each("vr_sample", *args)

    def arm_command(self, *args: Any) -> None:
        self._each("arm_command", *args)

    def tick(self, *args: Any) -> None:
        self.ticks += 1
        self._each("tick", *args)

    def event(self, *args: Any) -> None:
        self._each("event", *args)

    def close(self, summary: dict[str, Any] | None = None) -> None:
        self._each("close", summary)

    def image_timing(self, f: str) -> tuple[float, int]:
        """(seconds, frames) the camera encoders of format `f` spent."""
        rec = self.recorders[f]
        if f == "legacy":
            return rec.image_s, rec.n_images
        return sum(e.seconds for e in rec.image_encoders.values()), sum(e.frames for e in rec.image_encoders.values())


# ---------------------------------------------------------------- measuring


def _camera_frames(path: Path) -> dict[str, list[np.ndarray]]:
    log = load_log(path, keep=lambda topic: topic.startswith(CAMERA_PREFIX))
    return {t: decode_images(s.message(0).format, [m.data for m in s.messages()]) for t, s in log.streams.items() if s.data}


def _session(tee: TeeRecorder, result_meta: dict[str, Any], schema: Any) -> dict[str, Any]:
    """Sizes, channel bytes, timings and image quality of one session's logs."""
    duration = float(result_meta["duration_s"])
    out: dict[str, Any] = {"duration_s": duration, "ticks": tee.ticks, "formats": {}}
    reference = _camera_frames(tee.paths["png"])  # lossless: the rendered frames
    frames = {f: session_frames(tee.paths[f], schema)[0] for f in FORMATS[1:]}
    for f in FORMATS:
        path = tee.paths[f]
        size = path.stat().st_size
        cost = channel_bytes(load_log(path, check_format=False))
        image_s, n_images = tee.image_timing(f)
        row: dict[str, Any] = {
            "bytes": size, "bytes_per_s": round(size / duration), "channel_bytes": cost, "container_bytes": size - sum(cost.values()),
            "record_ms_per_tick": round(1e3 * tee.seconds[f] / max(tee.ticks, 1), 3),
            "image_encode_ms_per_frame": round(1e3 * image_s / n_images, 3) if n_images else None,
        }  # fmt: skip
        if f in ("h264", "jpeg"):
            got = _camera_frames(path)
            row["psnr_db"] = [psnr(a, b) for t in reference for a, b in zip(reference[t], got[t], strict=True)]
        if f != "legacy":  # every non-image feature converts back bit for bit, whatever the camera codec
            same = all(frames[f][k].tobytes() == frames["png"][k].tobytes() for k in frames["png"] if "images" not in k)
            row["non_image_features_identical"] = bool(same)
        out["formats"][f] = row
    return out


def _psnr_summary(values: list[float]) -> dict[str, float]:
    a = np.asarray(values)
    return {"min": round(float(a.min()), 2), "p5": round(float(np.percentile(a, 5)), 2), "median": round(float(np.median(a)), 2),
            "frames": int(a.size), "bound": IMAGE_PSNR_BOUND_DB, "within_bound": bool(a.min() >= IMAGE_PSNR_BOUND_DB)}  # fmt: skip


def _shares(sessions: list[dict[str, Any]], f: str) -> dict[str, float]:
    """Each channel's (and the container's) share of format f's bytes over every session."""
    total = sum(s["formats"][f]["bytes"] for s in sessions)
    by: dict[str, int] = {}
    for s in sessions:
        row = s["formats"][f]
        for topic, n in row["channel_bytes"].items():
            by[topic] = by.get(topic, 0) + n
        by["(container)"] = by.get("(container)", 0) + row["container_bytes"]
    return {k: round(v / total, 4) for k, v in sorted(by.items(), key=lambda kv: -kv[1])}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=None, help="sessions of the teleop_demo plan to record (default: params bench.session_logs)")
    ap.add_argument("--catalog", default=CATALOG, help="the object catalog (the objects stage's output)")
    args = ap.parse_args(argv)
    params = load_params()
    args.sessions = args.sessions or params.bench.session_logs
    cfg, sim = params.teleop_demo, params.sim
    catalog = load_catalog(args.catalog)
    plan = plan_pick_place(cfg, params.hand_demos, catalog, params.seed)
    by_variant = [[s for s in plan if s.variant == v] for v in cfg.variants]
    specs = [by_variant[k % len(by_variant)][k // len(by_variant)] for k in range(args.sessions)]  # shared 0, full 0, shared 1...
    schema = arm_hand_schema_for(hand_spec(sim.hand), sim.cameras, (sim.image_height, sim.image_width))
    probe = machine_probe_us()
    sessions = []
    with tempfile.TemporaryDirectory(prefix="bench_session_logs_") as tmp:
        for k, spec in enumerate(specs):
            tees: list[TeeRecorder] = []

            def tee(path: Path, **kw: Any) -> TeeRecorder:
                tees.append(TeeRecorder(path, **kw))
                return tees[-1]

            t0 = time.perf_counter()
            result = run_pick_place(sim, catalog, spec, MappingLimits.from_config(params.teleop), cfg.max_time_s,
                                    log_path=Path(tmp) / f"session_{spec.index:06d}", render=True, recorder_type=tee)  # fmt: skip
            row = _session(tees[0], result.meta, schema)
            row |= {"index": spec.index, "variant": spec.variant, "object": spec.object, "wall_s": round(time.perf_counter() - t0, 2)}
            sessions.append(row)
            b = {f: row["formats"][f]["bytes"] for f in FORMATS}
            print(f"[{k + 1}/{len(specs)}] session {spec.index} ({spec.variant}, {spec.object}, {row['duration_s']:.1f} s): "
                  + ", ".join(f"{f} {b[f] / 1e3:.0f} kB" for f in FORMATS) + f"; legacy/h264 {b['legacy'] / b['h264']:.2f}x", flush=True)  # fmt: skip
    total_s = sum(s["duration_s"] for s in sessions)
    per = {f: [s["formats"][f] for s in sessions] for f in FORMATS}
    total = {f: sum(r["bytes"] for r in per[f]) for f in FORMATS}
    report = {
        "sessions": len(sessions), "session_s": round(total_s, 2),
        "bytes_per_session": {f: round(total[f] / len(sessions)) for f in FORMATS},
        "bytes_per_s": {f: round(total[f] / total_s) for f in FORMATS},
        "ratio_legacy_over_h264": round(total["legacy"] / total["h264"], 2),
        "ratio_legacy_over": {f: round(total["legacy"] / total[f], 2) for f in FORMATS[1:]},
        "target_ratio": TARGET_RATIO, "meets_target": total["legacy"] / total["h264"] >= TARGET_RATIO,
        "image_psnr_db": {f: _psnr_summary([p for r in per[f] for p in r.pop("psnr_db")]) for f in ("h264", "jpeg")},
        "image_encode_ms_per_frame": {f: round(float(np.mean([r["image_encode_ms_per_frame"] for r in per[f]])), 3) for f in FORMATS},
        "record_ms_per_tick": {f: round(float(np.mean([r["record_ms_per_tick"] for r in per[f]])), 3) for f in FORMATS},
        "non_image_features_identical": all(r["non_image_features_identical"] for f in FORMATS[1:] for r in per[f]),
        "channel_share": {f: _shares(sessions, f) for f in FORMATS},
        "per_session": sessions,
        "notes": "Every format records the very same session (one run, each recorder call fanned out). legacy: format 2 "
        "(JSON, PNG level 1 in base64). h264/jpeg/png: format 3 (protobuf with Foxglove's schemas, sparse byte-shuffled "
        "tensors) with that camera codec. channel bytes: the channel's payloads zstd-compressed on their own plus its "
        "16-byte message index entries; container: the rest of the file. PSNR: RGB, each decoded frame against the "
        "lossless PNG log's (the render). Timings: this machine, the session loop running in this one process.",
        "machine": machine_info(probe),
    }  # fmt: skip
    report["wall_time_s"] = wall_time_s()
    write_report(report, BENCH.report, BENCH.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("bytes_per_session", "bytes_per_s", "ratio_legacy_over_h264", "image_psnr_db",
                                              "image_encode_ms_per_frame", "non_image_features_identical")}, indent=1))  # fmt: skip


if __name__ == "__main__":
    exit_on_error(main)

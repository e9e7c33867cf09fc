"""The check every dataset passes before its stage finishes: schema, values, timing, stats, metadata.

`validate_dataset` loads the dataset the way a consumer does (`LeRobotDataset(repo_id, root=...)`)
and raises DatasetError naming the dataset path, the episode and the feature of the first problem.
It returns a summary a stage writes into its metrics report.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.data.episodes import EpisodeMeta
from pipeline.data.hf_features import linear_features
from pipeline.data.lerobot_writer import DATASET_META, EPISODES_META, episode_summary
from pipeline.data.schema import PROVENANCE_PREFIX, DatasetSchema, FeatureSpec, Source
from pipeline.errors import DatasetError

TIMESTAMP_TOLERANCE_S = 1e-4  # LeRobot's own default `tolerance_s`
STAT_KEYS = ("mean", "std", "min", "max")


@linear_features()
def validate_dataset(root: str | Path, repo_id: str, schema: DatasetSchema, fps: int | None = None) -> dict[str, Any]:
    """Check the LeRobot dataset at `root` against `schema`; return its summary.

    Checks: LeRobot loads it (v3 format); its features equal the schema's (keys, dtypes, shapes,
    names) and it was written with this schema name and version; fps is `fps` when given; no NaN or
    Inf in any numeric feature; per episode, `timestamp` is frame_index / fps from 0 and
    `frame_index` is 0..T-1, `episode_index` and the global `index` are contiguous; provenance codes
    are `Source` values; stats exist and are finite for every feature; `meta/dexcopilot_episodes.jsonl`
    has one complete row per episode. Summary: `episodes`, `frames`, `per_source` (episodes, frames,
    successes, success_rate by episode source) and `frames_per_source` (by per-frame provenance).
    """
    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise DatasetError(f"{root}: not a LeRobot dataset (no meta/info.json); write it with write_lerobot_dataset")
    _check_written_schema(root, schema)
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    except Exception as e:  # any failure to load is the finding, whatever LeRobot raises
        raise DatasetError(f"{root}: LeRobot cannot load dataset {repo_id!r}: {type(e).__name__}: {e}") from e
    meta = ds.meta
    if not str(meta.info.codebase_version).startswith("v3"):
        raise DatasetError(f"{root}: LeRobot format {meta.info.codebase_version}, expected v3.x")
    if fps is not None and meta.fps != fps:
        raise DatasetError(f"{root}: fps is {meta.fps}, expected {fps}")
    _check_features(root, meta.features, schema)
    lengths = _check_frames(root, ds, schema, meta.fps)
    _check_videos(root, meta)
    _check_stats(root, meta.stats or {}, schema)
    rows = _check_episode_meta(root, lengths)
    return _summary(root, schema, rows, ds)


def _check_videos(root: Path, meta: Any) -> None:
    """Every video file holds exactly one frame per frame of the episodes it stores: an encoder that
    dropped a frame shifts every later image against its row (LeRobot reads video by timestamp)."""
    videos = [k for k, f in meta.features.items() if f.get("dtype") == "video"]
    if not videos:
        return
    import av

    episodes = meta.episodes.to_pandas()
    for key in videos:
        for (chunk, file), group in episodes.groupby([f"videos/{key}/chunk_index", f"videos/{key}/file_index"]):
            path = root / meta.info.video_path.format(video_key=key, chunk_index=int(chunk), file_index=int(file))
            with av.open(str(path)) as container:
                frames = sum(1 for packet in container.demux(video=0) if packet.size)
            want = int(group["length"].sum())
            if frames != want:
                raise DatasetError(
                    f"{path}: {frames} video frames for {want} dataset frames of {key} (episodes "
                    f"{int(group['episode_index'].min())}..{int(group['episode_index'].max())}): the encoder dropped frames; write the dataset again"
                )


def _check_written_schema(root: Path, schema: DatasetSchema) -> None:
    path = root / DATASET_META
    try:
        written = json.loads(path.read_text())["schema"]
    except (FileNotFoundError, KeyError, json.JSONDecodeError) as e:
        raise DatasetError(f"{path}: missing or unreadable dataset metadata ({type(e).__name__}: {e})") from None
    if (written.get("name"), written.get("version")) != (schema.name, schema.version):
        raise DatasetError(
            f"{root}: written with schema {written.get('name')} v{written.get('version')}, expected {schema.id}; "
            f"rebuild it (dvc repro) with this code"
        )


def _check_features(root: Path, features: Mapping[str, dict], schema: DatasetSchema) -> None:
    from lerobot.utils.constants import DEFAULT_FEATURES

    present = {k for k in features if k not in DEFAULT_FEATURES}
    for f in schema.features:
        if f.key not in present:
            raise DatasetError(f"{root}: feature '{f.key}' is missing; schema {schema.id} has {list(schema.keys)}")
        got = features[f.key]
        if got["dtype"] != f.dtype:
            raise DatasetError(
                f"{root}: feature '{f.key}' has dtype {got['dtype']}, schema {schema.id} expects {f.dtype}"
            )
        if tuple(got["shape"]) != f.shape:
            raise DatasetError(
                f"{root}: feature '{f.key}' has shape {tuple(got['shape'])}, schema {schema.id} expects {f.shape}"
            )
        if got.get("names") != f.lerobot()["names"]:
            raise DatasetError(
                f"{root}: feature '{f.key}' has names {got.get('names')}, "
                f"schema {schema.id} expects {f.lerobot()['names']}"
            )
    extra = sorted(present - set(schema.keys))
    if extra:
        raise DatasetError(f"{root}: features {extra} are not in schema {schema.id}")


def _check_stats(root: Path, stats: Mapping[str, Mapping[str, Any]], schema: DatasetSchema) -> None:
    path = root / "meta" / "stats.json"
    for f in schema.features:
        s = stats.get(f.key)
        if s is None or any(k not in s for k in STAT_KEYS):
            raise DatasetError(f"{path}: stats ({', '.join(STAT_KEYS)}) missing for feature '{f.key}'")
        for k in STAT_KEYS:
            v = np.asarray(s[k], dtype=np.float64)
            # LeRobot reduces N-D features over every axis but the last: (5, 3) gets (3,) stats
            if not f.is_visual and not _broadcasts(v.shape, f.shape):
                raise DatasetError(
                    f"{path}: stats '{k}' of feature '{f.key}' has shape {v.shape}, not broadcastable to {f.shape}"
                )
            if not np.all(np.isfinite(v)):
                raise DatasetError(f"{path}: stats '{k}' of feature '{f.key}' is not finite")


def _broadcasts(shape: tuple[int, ...], target: tuple[int, ...]) -> bool:
    try:
        return np.broadcast_shapes(shape, target) == target
    except ValueError:
        return False


def _check_frames(root: Path, ds: Any, schema: DatasetSchema, fps: int) -> list[int]:
    """Per-episode checks of the data columns; return the episode lengths in episode order."""
    table = ds.hf_dataset.with_format("numpy")
    episodes = ds.meta.episodes
    if len(table) != ds.meta.total_frames:
        raise DatasetError(f"{root}: {len(table)} frames in data/, meta/info.json says {ds.meta.total_frames}")
    if len(episodes) != ds.meta.total_episodes:
        raise DatasetError(
            f"{root}: {len(episodes)} episodes in meta/episodes, meta/info.json says {ds.meta.total_episodes}"
        )
    numeric = [f for f in schema.features if not f.is_visual]
    lengths: list[int] = []
    for position in range(len(episodes)):
        ep = episodes[position]
        where = f"{root}: episode {position}"
        if ep["episode_index"] != position:
            raise DatasetError(
                f"{where}: episode indices are not contiguous (found {ep['episode_index']} at position {position})"
            )
        start, stop = int(ep["dataset_from_index"]), int(ep["dataset_to_index"])
        n = stop - start
        if n <= 0 or n != ep["length"] or stop > len(table):
            raise DatasetError(f"{where}: frame range [{start}, {stop}) does not match its length {ep['length']}")
        rows = table[start:stop]
        _expect(where, "index", rows["index"], np.arange(start, stop))
        _expect(where, "episode_index", rows["episode_index"], np.full(n, position))
        _expect(where, "frame_index", rows["frame_index"], np.arange(n))
        _check_values(where, rows, n, fps, numeric)
        lengths.append(n)
    return lengths


def _check_values(where: str, rows: Mapping[str, np.ndarray], n: int, fps: int, numeric: list[FeatureSpec]) -> None:
    """One episode's timestamps, finiteness and provenance codes."""
    ts = np.asarray(rows["timestamp"], dtype=np.float64)
    bad = np.flatnonzero(np.abs(ts - np.arange(n) / fps) > TIMESTAMP_TOLERANCE_S)
    if bad.size:
        i = int(bad[0])
        raise DatasetError(
            f"{where}: feature 'timestamp' is {ts[i]:.6f} s at frame {i}, expected {i / fps:.6f} s "
            f"(1/{fps} s spacing from 0; {bad.size} frames off)"
        )
    sources = {s.value for s in Source}
    for f in numeric:
        values = np.asarray(rows[f.key])
        if np.issubdtype(values.dtype, np.floating) and not np.all(np.isfinite(values)):
            frames = np.flatnonzero(~np.isfinite(values.reshape(n, -1)).all(axis=1))
            raise DatasetError(
                f"{where}: feature '{f.key}' has NaN/Inf at frames {frames[:10].tolist()} ({frames.size} frames)"
            )
        if _is_source_key(f.key):
            unknown = sorted(set(np.unique(values).tolist()) - sources)
            if unknown:
                raise DatasetError(
                    f"{where}: feature '{f.key}' has unknown source codes {unknown}; known: {sorted(sources)}"
                )


def _is_source_key(key: str) -> bool:
    return key.startswith(PROVENANCE_PREFIX) and key.endswith("_source")


def _expect(where: str, key: str, got: np.ndarray, expected: np.ndarray) -> None:
    got = np.asarray(got).reshape(-1)
    if got.shape != expected.shape or not np.array_equal(got, expected):
        i = int(np.flatnonzero(got != expected)[0]) if got.shape == expected.shape else 0
        raise DatasetError(f"{where}: feature '{key}' is not contiguous: {got[i]} at frame {i}, expected {expected[i]}")


def _check_episode_meta(root: Path, lengths: list[int]) -> list[dict[str, Any]]:
    path = root / EPISODES_META
    if not path.is_file():
        raise DatasetError(f"{path}: per-episode metadata missing; write the dataset with write_lerobot_dataset")
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if len(rows) != len(lengths):
        raise DatasetError(f"{path}: {len(rows)} episode rows for {len(lengths)} episodes")
    for position, (row, n) in enumerate(zip(rows, lengths, strict=True)):
        where = f"{path}: episode {position}"
        if row.get("episode_index") != position:
            raise DatasetError(f"{where}: row has episode_index {row.get('episode_index')!r}")
        if row.get("length") != n:
            raise DatasetError(f"{where}: row says {row.get('length')} frames, the data has {n}")
        EpisodeMeta.from_json({**row, "index": row.get("staged_index")}, where)  # every field present and valid
    return rows


def _summary(root: Path, schema: DatasetSchema, rows: list[dict[str, Any]], ds: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "dataset": str(root),
        "schema": schema.name,
        "schema_version": schema.version,
        **episode_summary(rows),
    }
    source_keys = [k for k in schema.keys if _is_source_key(k)]
    if source_keys:
        table = ds.hf_dataset.with_format("numpy").select_columns(source_keys)
        out["frames_per_source"] = {}
        for key in source_keys:
            codes, counts = np.unique(np.asarray(table[key]).reshape(-1), return_counts=True)
            out["frames_per_source"][key] = {Source(int(c)).label: int(k) for c, k in zip(codes, counts, strict=True)}
    return out

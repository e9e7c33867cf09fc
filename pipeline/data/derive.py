"""Derived datasets: a project LeRobot dataset plus features computed from its own columns, videos reused.

`derive_dataset` reads every frame of a source dataset, calls `compute` on the input columns it names
and writes a new LeRobot v3 dataset: the source's columns unchanged (or, for the features it
`replaces`, recomputed: e.g. `action` in another action space), the new features beside them (in
`meta/info.json`, `meta/stats.json` and the per-episode stats of `meta/episodes/`), the source's videos
hard-linked (copied where the filesystem cannot link), its tasks and per-episode rows copied, and a card
that records where it came from. It is built in a sibling `.<name>.partial` folder, validated there,
and only then replaces the previous output, so a failure leaves the old dataset in place. Nothing is
re-recorded: a new model for the derived features re-derives from the same source.

Why hard links: no project code writes into a finished dataset (every writer builds a new folder and
`os.replace`s it), so a link never sees a later change of its source, and the derived dataset costs no
second copy of the videos on disk. DVC hashes the linked files like any other.

It is one pass over the data (about 40-75 s for 29k frames of raw taxels on this 2-core machine, most
of it LeRobot's per-episode stats and the validation), so it does not resume: a rerun starts over.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.artifacts import json_default
from pipeline.data.lerobot_writer import CARD, DATASET_META, EPISODES_META, _schema_json, _sort_stats, _write_card, code_version, episode_summary
from pipeline.data.schema import DatasetSchema, FeatureSpec
from pipeline.data.read import INDEX_COLUMNS, column_numpy, read_schema
from pipeline.data.validate import validate_dataset
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths

Compute = Callable[[Mapping[str, np.ndarray]], Mapping[str, np.ndarray]]
log = logging.getLogger(__name__)
BATCH_FRAMES = 4096  # frames per `compute` call: bounds memory, sets the progress bar's step
_REWRITTEN = {"meta/info.json", "meta/stats.json", DATASET_META, CARD}  # written fresh; data/ and meta/episodes/ too


def derived_schema(source: DatasetSchema, name: str, added: Sequence[FeatureSpec], replaced: Sequence[FeatureSpec] = ()) -> DatasetSchema:
    """`source`'s features with `added` after its last `observation.*` feature and `replaced` in place of
    the source's features of the same keys, under a new name."""
    swap = {f.key: f for f in replaced}
    feats = [swap.get(f.key, f) for f in source.features]
    at = max((i + 1 for i, f in enumerate(feats) if f.key.startswith("observation.")), default=len(feats))
    return DatasetSchema(name, source.version, (*feats[:at], *added, *feats[at:]))


def tree_digest(root: str | Path) -> str:
    """sha256 over every file under `root` (relative path and content, in path order): a dataset's identity."""
    root = Path(root)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        with p.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def derive_dataset(
    source: DatasetPaths, out: DatasetPaths, name: str, added: Sequence[FeatureSpec], inputs: Sequence[str], compute: Compute,
    card_info: Mapping[str, Any], *, progress: bool = True, batch_frames: int = BATCH_FRAMES, replaced: Sequence[FeatureSpec] = (),
) -> dict[str, Any]:  # fmt: skip
    """Write `source` plus the features `added`, and with the features `replaced` recomputed (both by
    `compute` from the columns `inputs`), as `out`.

    compute: {input key: (n, *shape)} -> {added or replaced key: (n, *shape)} of those features' dtype,
    for n frames of whole episodes in order (batches end at episode boundaries; it must not depend on
    how episodes are batched). `inputs` may name LeRobot's `episode_index` and `frame_index` too.
    card_info as for `write_lerobot_dataset`; the card also records the source (path, repo id, code
    version, sha256 of its files). Returns the validation summary plus `derived_from`, `compute_s`
    (seconds inside `compute`) and `frames_per_s`.
    """
    import pyarrow.parquet as pq
    from lerobot.datasets.feature_utils import get_hf_features_from_features  # ~4 s; imports `datasets` and its arrow types
    from tqdm import tqdm

    src = Path(source.root)
    src_schema = read_schema(src)
    missing = [k for k in inputs if k not in src_schema.keys and k not in INDEX_COLUMNS]
    if missing:
        raise DatasetError(f"{src}: features {missing} are not in its schema {src_schema.id}; it has {list(src_schema.keys)}")
    clash = [f.key for f in added if f.key in src_schema.keys]
    if clash:
        raise DatasetError(f"{src}: already has features {clash}; derive from the dataset without them")
    absent = [f.key for f in replaced if f.key not in src_schema.keys]
    if absent:
        raise DatasetError(f"{src}: has no features {absent} to replace; it has {list(src_schema.keys)}")
    schema = derived_schema(src_schema, name, added, replaced)
    added_schema = DatasetSchema(name, schema.version, (*added, *replaced))
    root = Path(out.root)
    staging = root.with_name(f".{root.name}.partial")
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    derived_from = {"dataset": str(source.root), "repo_id": source.repo_id, "schema": src_schema.id,
                    "code_version": json.loads((src / DATASET_META).read_text()).get("code_version"), "sha256": tree_digest(src)}  # fmt: skip
    try:
        _copy_unchanged(src, staging)
        info = _write_info(src, staging, schema)
        hf_metadata = get_hf_features_from_features(info.features).arrow_schema.metadata
        files = sorted((src / "data").glob("*/*.parquet"))
        total = sum(pq.ParquetFile(p).metadata.num_rows for p in files)
        bar = tqdm(total=total, desc=f"deriving {out.repo_id}", unit="frame", disable=not progress)
        ep_stats: dict[int, dict[str, dict[str, np.ndarray]]] = {}
        compute_s = 0.0
        for path in files:
            dst = staging / path.relative_to(src)
            compute_s += _derive_file(path, dst, schema, added_schema, inputs, compute, batch_frames, hf_metadata, ep_stats, bar)
        bar.close()
        _write_episode_stats(src, staging, (*added, *replaced), ep_stats)
        _write_stats(src, staging, (*added, *replaced), ep_stats)
        rows = [json.loads(line) for line in (src / EPISODES_META).read_text().splitlines() if line.strip()]
        summary, version = episode_summary(rows), code_version()
        card = {**card_info, "derived_from": derived_from, "added_features": [f.key for f in added], "replaced_features": [f.key for f in replaced]}
        meta = {"schema": _schema_json(schema), "code_version": version, "fps": info.fps, "repo_id": out.repo_id, **summary, "card_info": card}
        (staging / DATASET_META).write_text(json.dumps(meta, indent=2, sort_keys=True, default=json_default) + "\n")
        _write_card(staging, info, schema, summary, card, version, out.repo_id)
        log.info("%s: validating %s", out.repo_id, staging)
        report = validate_dataset(staging, out.repo_id, schema, fps=info.fps)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if root.exists():
        shutil.rmtree(root)
    os.replace(staging, root)
    report["dataset"] = str(out.root)
    return {**report, "derived_from": derived_from, "compute_s": round(compute_s, 3), "frames_per_s": round(total / max(compute_s, 1e-9), 1)}


def _episode_batches(episodes: np.ndarray, batch_frames: int) -> list[tuple[int, int]]:
    """[start, stop) row ranges of whole episodes (rows of an episode are contiguous), about `batch_frames` each."""
    if not len(episodes):
        return []
    ends = [*(np.flatnonzero(np.diff(episodes)) + 1).tolist(), len(episodes)]
    out, start = [], 0
    for end in ends:
        if end - start >= batch_frames or end == len(episodes):
            out.append((start, end))
            start = end
    return out


# ---------------------------------------------------------------- steps


def _copy_unchanged(src: Path, dst: Path) -> None:
    """Everything but the data files and the metadata that changes: videos hard-linked, the rest copied."""
    for p in sorted(q for q in src.rglob("*") if q.is_file()):
        rel = p.relative_to(src).as_posix()
        if rel in _REWRITTEN or rel.startswith(("data/", "meta/episodes/")):
            continue
        target = dst / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if rel.startswith("videos/"):
            try:
                os.link(p, target)
                continue
            except OSError:  # another filesystem, or one without hard links
                pass
        shutil.copy2(p, target)


def _write_info(src: Path, dst: Path, schema: DatasetSchema) -> Any:
    """meta/info.json with the added features in schema order (LeRobot's own fields last, as written)."""
    from lerobot.datasets.io_utils import load_info, write_info

    info = load_info(src)
    own = {k: v for k, v in info.features.items() if k not in schema.keys}
    source = read_schema(src)
    info.features = {**{k: (info.features.get(k) if k in source.keys and source[k] == schema[k] else None) or schema[k].lerobot()
                        for k in schema.keys}, **own}  # fmt: skip
    write_info(info, dst)
    return info


def _derive_file(
    src: Path, dst: Path, schema: DatasetSchema, added: DatasetSchema, inputs: Sequence[str], compute: Compute, batch_frames: int,
    hf_metadata: Mapping[bytes, bytes], ep_stats: dict[int, dict[str, dict[str, np.ndarray]]], bar: Any,
) -> float:  # fmt: skip
    """One data file: its table with the added columns; each episode's stats of them into `ep_stats`.
    Returns the seconds spent in `compute`."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    from lerobot.datasets.compute_stats import compute_episode_stats
    from lerobot.datasets.feature_utils import get_hf_features_from_features

    table = pq.read_table(src)
    n = table.num_rows
    columns = {k: table.column(k).to_numpy() if k in INDEX_COLUMNS else column_numpy(table.column(k), schema[k], src) for k in inputs}
    out: dict[str, list[np.ndarray]] = {f.key: [] for f in added.features}
    spent = 0.0
    for start, stop in _episode_batches(table.column("episode_index").to_numpy(), batch_frames):
        t0 = time.perf_counter()
        got = dict(compute({k: v[start:stop] for k, v in columns.items()}))
        spent += time.perf_counter() - t0
        for k, v in added.check_frames(got, f"{src}: frames {start}..{stop - 1}").items():
            out[k].append(v)
        bar.update(stop - start)
    values = {k: np.concatenate(v) if v else np.zeros((0, *added[k].shape), np.dtype(added[k].dtype)) for k, v in out.items()}
    if any(len(v) != n for v in values.values()):
        raise DatasetError(f"{src}: compute returned {[len(v) for v in values.values()]} frames for {n}")
    hf = get_hf_features_from_features({f.key: f.lerobot() for f in added.features})
    episodes = table.column("episode_index").to_numpy()
    in_table = [f.key for f in schema.features if f.dtype != "video"]  # videos live in their own files, not in data/
    for f in added.features:
        field = hf.arrow_schema.field(f.key)
        storage = _nested_list(values[f.key], field.type.storage_type if isinstance(field.type, pa.ExtensionType) else field.type)
        array = pa.ExtensionArray.from_storage(field.type, storage) if isinstance(field.type, pa.ExtensionType) else storage
        if f.key in table.column_names:  # a replaced feature keeps its place
            table = table.set_column(table.column_names.index(f.key), field, array)
        else:
            table = table.add_column(in_table.index(f.key), field, array)
    lerobot = {f.key: f.lerobot() for f in added.features}
    log.info("%s: per-episode stats of %s (LeRobot's, quantiles included)", src, list(lerobot))
    for ep in np.unique(episodes):
        if int(ep) in ep_stats:
            raise DatasetError(f"{src}: episode {int(ep)} continues from another data file; LeRobot v3 keeps an episode in one file")
        rows = episodes == ep
        ep_stats[int(ep)] = compute_episode_stats({k: v[rows] for k, v in values.items()}, lerobot)
    table = table.replace_schema_metadata(hf_metadata)
    dst.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, dst, compression="snappy", use_dictionary=True, row_group_size=max(1, _row_group_size(src)))
    return spent


def _write_episode_stats(src: Path, dst: Path, added: Sequence[FeatureSpec], ep_stats: Mapping[int, Mapping[str, Mapping[str, np.ndarray]]]) -> None:
    """meta/episodes/*.parquet with `stats/<key>/<stat>` columns of the added features, after the source's."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    for path in sorted((src / "meta" / "episodes").glob("*/*.parquet")):
        table = pq.read_table(path)
        index = table.column("episode_index").to_pylist()
        lacking = [e for e in index if e not in ep_stats]
        if lacking:
            raise DatasetError(f"{path}: episodes {lacking[:10]} have no frames in {src / 'data'}")
        at = max((i + 1 for i, c in enumerate(table.column_names) if c.startswith("stats/observation.")), default=table.num_columns)
        for f in added:
            for stat in ep_stats[index[0]][f.key]:
                values = [np.asarray(ep_stats[e][f.key][stat]).tolist() for e in index]
                column = f"stats/{f.key}/{stat}"
                if column in table.column_names:  # a replaced feature's stats, in their place
                    table = table.set_column(table.column_names.index(column), column, pa.array(values))
                    continue
                table = table.add_column(at, column, pa.array(values))
                at += 1
        target = dst / path.relative_to(src)
        target.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, target)


def _write_stats(src: Path, dst: Path, added: Sequence[FeatureSpec], ep_stats: Mapping[int, Mapping[str, Any]]) -> None:
    """meta/stats.json: the source's stats plus the added features' over every episode (LeRobot's aggregation)."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.io_utils import load_stats, write_stats

    stats = load_stats(src) or {}
    keys = {f.key for f in added}
    stats |= aggregate_stats([{k: v for k, v in s.items() if k in keys} for _, s in sorted(ep_stats.items())])
    write_stats(stats, dst)
    _sort_stats(dst / "meta" / "stats.json")


# ---------------------------------------------------------------- arrow helpers


def _row_group_size(path: Path) -> int:
    import pyarrow.parquet as pq

    md = pq.ParquetFile(path).metadata
    return max(md.row_group(i).num_rows for i in range(md.num_row_groups)) if md.num_row_groups else 1


def _nested_list(values: np.ndarray, storage_type: Any) -> Any:
    """(n, *shape) numpy -> the arrow storage array of `storage_type` (nested lists, outermost per frame)."""
    import pyarrow as pa

    types, t = [], storage_type
    while pa.types.is_list(t) or pa.types.is_fixed_size_list(t) or pa.types.is_large_list(t):
        types.append(t)
        t = t.value_type
    flat: Any = pa.array(np.ascontiguousarray(values).reshape(-1), type=t)
    sizes = values.shape[1:]
    for depth in range(len(types) - 1, -1, -1):
        size, ltype = int(sizes[depth]), types[depth]
        count = len(flat) // size
        if pa.types.is_fixed_size_list(ltype):
            flat = pa.FixedSizeListArray.from_arrays(flat, type=ltype)
        else:
            offsets = pa.array(np.arange(0, (count + 1) * size, size, dtype=np.int64 if pa.types.is_large_list(ltype) else np.int32))
            flat = pa.ListArray.from_arrays(offsets, flat, type=ltype) if pa.types.is_list(ltype) else pa.LargeListArray.from_arrays(offsets, flat, type=ltype)
    return flat


"""Builds a LeRobot v3 dataset, its per-episode metadata and its card from every staged episode.

Output under `out_root` (LeRobot's own files, plus three of the project's):
- `data/`, `meta/info.json`, `meta/stats.json`, `meta/tasks.parquet`, `meta/episodes/` (LeRobot);
- `meta/dexcopilot_episodes.jsonl`: one JSON object per dataset episode, in episode order: its
  `episode_index` in the dataset, `staged_index` in the collection plan, `length`, `source`, `task`,
  `object_name`, `seed`, `success`, `signals`, `params`. LeRobot's episode table has no field for
  arbitrary values (its writer builds the rows itself), so they live beside it;
- `meta/dexcopilot.json`: schema name, version and features with units, code version, counts;
- `README.md`: the dataset card (LeRobot's template, the project's description).
Per-frame provenance is a feature of the data itself (`provenance.hand_source`, see schema.py).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from pipeline.artifacts import json_default
from pipeline.data.episodes import EpisodeStore
from pipeline.data.hf_features import linear_features
from pipeline.data.schema import DatasetSchema, Source
from pipeline.errors import DatasetError

EPISODES_META = "meta/dexcopilot_episodes.jsonl"
DATASET_META = "meta/dexcopilot.json"
CARD = "README.md"
REPO_ROOT = Path(__file__).resolve().parents[2]
# LeRobot appends each episode's video to its camera's current file by re-muxing the whole file, so a
# file that grows to LeRobot's default 200 MB makes writing quadratic in episodes (two thirds of a
# 100-session arm-hand dataset's write time). At 96 x 128 an episode is ~0.2 MB a camera: files of
# 2 MB hold ~10 episodes each, and the decoded frames are the same.
VIDEO_FILE_MB = 2


@linear_features()  # LeRobot's dataset opens and copies of Features: same objects, linear time
def write_lerobot_dataset(
    store: EpisodeStore,
    out_root: str | Path,
    repo_id: str,
    schema: DatasetSchema,
    fps: int = 30,
    card_info: Mapping[str, Any] | None = None,
    *,
    progress: bool = True,
    check: Callable[[Path], object] | None = None,
) -> Path:
    """Write every finished episode of `store`, in staged-index order, as a LeRobot dataset at `out_root`.

    The dataset is built in a sibling `.<name>.partial` folder; `check(folder)` (e.g. validation) runs
    on it there, and any previous `out_root` is replaced only once it is complete and checked, so a
    failure leaves the previous dataset in place. The same staged episodes give byte-identical parquet files.
    card_info: what produced the data, shown in the card and `meta/dexcopilot.json`: `description`
    (str), `params` (the stage's params section), `license`, `simulated` (default True: the card
    says teleop/operator episodes come from a simulated operator) and any other JSON-able keys.
    Returns `out_root`.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset  # ~4 s import: only when writing
    from tqdm import tqdm

    from pipeline.data.lerobot_stats import fast_stats

    _quiet_encoders()
    out_root = Path(out_root)
    indices = store.done_indices()
    if not indices:
        raise DatasetError(f"{store.root}: no finished episodes to write into {out_root}; run the collection first")
    staging = out_root.with_name(f".{out_root.name}.partial")
    if staging.exists():
        shutil.rmtree(staging)
    staging.parent.mkdir(parents=True, exist_ok=True)
    ds: LeRobotDataset | None = None
    try:
        ds = LeRobotDataset.create(
            repo_id, fps=fps, features=schema.lerobot_features(), root=staging,
            use_videos=schema.has_videos, video_backend="pyav", streaming_encoding=schema.has_videos,
            encoder_queue_maxsize=0,  # unbounded: a full queue makes LeRobot drop frames (silently shifting every later frame)
            video_files_size_in_mb=VIDEO_FILE_MB,
        )  # fmt: skip
        with _quiet_datasets(), _skip_image_embedding(schema), fast_stats():  # LeRobot's statistics, same numbers
            bar = tqdm(indices, desc=f"writing {repo_id}", unit="episode", disable=not progress)
            rows = [_add_episode(ds, store, index, position, schema) for position, index in enumerate(bar)]
        ds.finalize()
        _sort_stats(staging / "meta" / "stats.json")
        _write_json_lines(staging / EPISODES_META, rows)
        summary, version, card = episode_summary(rows), code_version(), dict(card_info or {})
        meta = {"schema": _schema_json(schema), "code_version": version, "fps": fps, "repo_id": repo_id}
        meta |= {**summary, "card_info": card}
        (staging / DATASET_META).write_text(json.dumps(meta, indent=2, sort_keys=True, default=json_default) + "\n")
        _write_card(staging, ds.meta.info, schema, summary, card, version, repo_id)
        ds = None
        if check is not None:
            check(staging)
    except BaseException:
        if ds is not None:  # close LeRobot's writers now, or their finalizers write into staging later
            with contextlib.suppress(Exception):
                ds.finalize()
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if out_root.exists():
        shutil.rmtree(out_root)
    os.replace(staging, out_root)
    return out_root


def code_version() -> str:
    """`git rev-parse HEAD` of this checkout, `+dirty` when tracked files changed; `unknown` outside git."""
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # read-only: never refresh the index
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=REPO_ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


# ---------------------------------------------------------------- helpers


def _quiet_encoders() -> None:
    """Keep the video encoders' chatter out of a stage's output, for this process: SVT-AV1 prints ~20 lines
    of its settings for every video it encodes (SVT_LOG=1: errors only, unless set), and libav an info line
    for every chunk file LeRobot concatenates (LeRobot's encoder hands libav its default logger back after
    each video). A full `dvc repro` printed ~12,000 such lines. The encoded bytes do not depend on either."""
    import av

    os.environ.setdefault("SVT_LOG", "1")
    av.logging.set_libav_level(av.logging.WARNING)


@contextlib.contextmanager
def _quiet_datasets() -> Iterator[None]:
    """Hide `datasets`' per-episode progress bars (ours shows episodes) and restore the setting after."""
    import datasets

    was_enabled = datasets.is_progress_bar_enabled()
    datasets.disable_progress_bars()
    try:
        yield
    finally:
        if was_enabled:
            datasets.enable_progress_bars()


@contextlib.contextmanager
def _skip_image_embedding(schema: DatasetSchema) -> Iterator[None]:
    """Skip LeRobot's per-row image embedding pass when there are no images to embed (videos live in
    their own files, so only `image` features need it).

    `DatasetWriter._save_episode_data` maps `embed_table_storage` over every row of every episode;
    without image columns it returns the table unchanged, yet it takes ~75% of the write time with
    raw tactile (about 3 ms a frame). Only the writer module's reference is swapped, for this block.
    """
    from lerobot.datasets import dataset_writer

    if any(f.dtype == "image" for f in schema.features) or not hasattr(dataset_writer, "embed_images"):
        yield
        return
    original = dataset_writer.embed_images
    dataset_writer.embed_images = lambda dataset: dataset
    try:
        yield
    finally:
        dataset_writer.embed_images = original


def _add_episode(ds: Any, store: EpisodeStore, index: int, position: int, schema: DatasetSchema) -> dict[str, Any]:
    """Add staged episode `index` as dataset episode `position`; return its metadata row."""
    ep = store.load(index)
    frames = schema.check_frames(ep.frames, f"{store.root}: staged episode {index}")
    n = frames[schema.keys[0]].shape[0]
    for t in range(n):
        frame: dict[str, Any] = {k: frames[k][t] for k in schema.keys}
        frame["task"] = ep.meta.task
        ds.add_frame(frame)
    ds.save_episode()
    row = ep.meta.to_json()
    if row.pop("index") != index:
        raise DatasetError(f"{store.root}: the sidecar of episode {index} says index {ep.meta.index}; re-stage it")
    return {"episode_index": position, "staged_index": index, "length": n, **row}


def _sort_stats(path: Path) -> None:
    """Rewrite LeRobot's stats.json with sorted keys: its key order follows set iteration (the hash seed)."""
    path.write_text(json.dumps(json.loads(path.read_text()), indent=4, sort_keys=True))


def _write_json_lines(path: Path, rows: list[dict[str, Any]]) -> None:
    path.write_text("".join(json.dumps(r, sort_keys=True, default=json_default) + "\n" for r in rows))


def episode_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Episode, frame and success counts, overall and per episode source, from episode metadata rows."""
    by_source: dict[str, dict[str, Any]] = {}
    for r in rows:
        s = by_source.setdefault(r["source"], {"episodes": 0, "frames": 0, "successes": 0})
        s["episodes"] += 1
        s["frames"] += r["length"]
        s["successes"] += int(r["success"])
    for s in by_source.values():
        s["success_rate"] = s["successes"] / s["episodes"]
    order = sorted(by_source, key=lambda name: Source.parse(name).value)
    return {
        "episodes": len(rows),
        "frames": sum(r["length"] for r in rows),
        "successes": sum(int(r["success"]) for r in rows),
        "per_source": {name: by_source[name] for name in order},
    }


def _schema_json(schema: DatasetSchema) -> dict[str, Any]:
    return {
        "name": schema.name,
        "version": schema.version,
        "features": {
            f.key: {**f.lerobot(), "shape": list(f.shape), "unit": f.unit, "description": f.description}
            for f in schema.features
        },
    }


def _write_card(
    root: Path,
    info: Any,
    schema: DatasetSchema,
    summary: dict[str, Any],
    card: dict[str, Any],
    version: str,
    repo_id: str,
) -> None:
    """README.md from LeRobot's card template, with what produced the data and its per-source counts."""
    from lerobot.datasets.utils import create_lerobot_dataset_card

    lines = [
        card.get("description", f"The `{schema.name}` dataset of dexcopilot."),
        "",
        f"- **Schema:** `{schema.name}` version {schema.version}",
        f"- **Code version:** `{version}`",
        f"- **Episodes:** {summary['episodes']}, **frames:** {summary['frames']}, **fps:** {info.fps}",
        f"- **Per-episode metadata:** `{EPISODES_META}`; per-frame action source: `provenance.*_source` "
        f"({', '.join(f'{s.value}={s.label}' for s in Source)})",
        "",
        "| source | episodes | frames | successes | success rate |",
        "|---|---|---|---|---|",
    ]
    for name, s in summary["per_source"].items():
        lines.append(f"| {name} | {s['episodes']} | {s['frames']} | {s['successes']} | {s['success_rate']:.1%} |")
    if card.get("simulated", True) and set(summary["per_source"]) & {Source.TELEOP.label, Source.OPERATOR.label}:
        lines += [
            "",
            "In simulation, `teleop` and `operator` episodes come from a simulated operator model, not a person.",
        ]
    lines += ["", "### Features", "", "| key | dtype | shape | unit | description |", "|---|---|---|---|---|"]
    lines += [f"| `{f.key}` | {f.dtype} | {f.shape} | {f.unit} | {f.description} |" for f in schema.features]
    lines += _json_block("Parameters", card.get("params", {}))
    other = {k: v for k, v in card.items() if k not in ("description", "params", "license", "simulated")}
    if other:
        lines += _json_block("Other information", other)
    readme = create_lerobot_dataset_card(
        tags=["dexcopilot", schema.name], dataset_info=info, license=card.get("license"), repo_id=repo_id,
        dataset_description="\n".join(lines),
    )  # fmt: skip
    readme.save(root / CARD)


def _json_block(title: str, value: Any) -> list[str]:
    return ["", f"### {title}", "", "```json", json.dumps(value, indent=2, sort_keys=True, default=json_default), "```"]

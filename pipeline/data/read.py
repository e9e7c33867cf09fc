"""Reading a project dataset back: LeRobot offline (decoded with PyAV), its schema and per-episode metadata rows, its columns."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.data.hf_features import linear_features
from pipeline.data.lerobot_writer import DATASET_META, EPISODES_META
from pipeline.data.schema import DatasetSchema, FeatureSpec
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths

INDEX_COLUMNS = ("episode_index", "frame_index")  # LeRobot's own columns a reader (or a derived feature's `compute`) may ask for


@linear_features()
def open_dataset(paths: DatasetPaths) -> Any:
    """The `LeRobotDataset` a previous stage wrote, offline, decoded with PyAV. A dataset that does
    not load is a DatasetError naming the damaged file (a parquet file cut short, say) and the fix."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(paths.root)
    if not (root / "meta" / "info.json").is_file():
        raise DatasetError(f"{root}: no dataset here (no meta/info.json); run the stage that writes it (dvc repro)")
    fix = "it is damaged: restore it with `dvc checkout` or rebuild it with `dvc repro`"
    if bad := damaged_files(root):  # a cut-off parquet file: say which before LeRobot spends a minute failing
        raise DatasetError(f"{', '.join(map(str, bad))}: not a readable parquet file of dataset {paths.repo_id!r}; {fix}")
    try:
        return LeRobotDataset(paths.repo_id, root=root, video_backend="pyav")
    except Exception as e:  # datasets/pyarrow raise many kinds; the finding is that the dataset is damaged
        raise DatasetError(f"{root}: cannot load dataset {paths.repo_id!r} ({type(e).__name__}: {str(e).splitlines()[0][:200]}); {fix}") from None


def damaged_files(root: Path) -> list[Path]:
    """The parquet files under `root` that pyarrow cannot open (truncated, overwritten)."""
    import pyarrow.parquet as pq

    bad = []
    for p in sorted(root.rglob("*.parquet")):
        try:
            pq.ParquetFile(p).metadata  # reads the footer: a cut-off file fails here
        except Exception:  # noqa: BLE001 - any failure to read the footer means the file is damaged
            bad.append(p)
    return bad


def camera_keys(root: str | Path) -> list[str]:
    """The camera features (video or image) of the LeRobot dataset at `root`, from meta/info.json in
    feature order: what `LeRobotDatasetMetadata(...).camera_keys` gives, without loading the episodes'
    metadata (~1-2 s in `datasets`)."""
    info = Path(root) / "meta" / "info.json"
    if not info.is_file():
        raise DatasetError(f"{root}: no dataset here (no meta/info.json); run the stage that writes it (dvc repro)")
    features = json.loads(info.read_text())["features"]
    return [k for k, f in features.items() if f["dtype"] in ("video", "image")]


def episode_rows(root: str | Path) -> list[dict[str, Any]]:
    """The per-episode metadata rows (source, success, params, events...) of a dexcopilot dataset."""
    return [json.loads(line) for line in (Path(root) / EPISODES_META).read_text().splitlines() if line.strip()]


def frame_columns(root: str | Path, keys: list[str]) -> dict[str, Any]:
    """{key: (total_frames, *shape) numpy} of the non-video features `keys` (and LeRobot's `episode_index` /
    `frame_index`) of the dataset at `root`, read from its parquet files in episode order (no video decoded)."""
    import pyarrow.parquet as pq

    schema = read_schema(root)
    files = sorted((Path(root) / "data").glob("*/*.parquet"))
    if not files:
        raise DatasetError(f"{root}: no data files (data/*/*.parquet); run the stage that writes it (dvc repro)")
    parts: dict[str, list[Any]] = {k: [] for k in keys}
    for path in files:
        table = pq.read_table(path, columns=keys)
        for k in keys:
            parts[k].append(table.column(k).to_numpy() if k in INDEX_COLUMNS else column_numpy(table.column(k), schema[k], path))
    out = {k: np.concatenate(v) for k, v in parts.items()}
    if "episode_index" in out and "frame_index" in out:
        order = np.lexsort((out["frame_index"], out["episode_index"]))
        out = {k: v[order] for k, v in out.items()}
    return out


def read_schema(root: str | Path) -> DatasetSchema:
    """The schema a project dataset was written with (`meta/dexcopilot.json`), units and descriptions included."""
    path = Path(root) / DATASET_META
    if not (Path(root) / "meta" / "info.json").is_file():
        raise DatasetError(f"{root}: no dataset here (no meta/info.json); run the stage that writes it (dvc repro)")
    try:
        written = json.loads(path.read_text())["schema"]
        order = list(json.loads((Path(root) / "meta" / "info.json").read_text())["features"])  # column order (metadata keys are sorted)
        features = tuple(
            FeatureSpec(key, f["dtype"], tuple(f["shape"]), None if f["names"] is None else tuple(f["names"]), f["unit"], f["description"])
            for key, f in sorted(written["features"].items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))
        )
        return DatasetSchema(written["name"], int(written["version"]), features)
    except (FileNotFoundError, KeyError, TypeError, json.JSONDecodeError) as e:
        raise DatasetError(f"{path}: not a dexcopilot dataset's metadata ({type(e).__name__}: {e}); run the stage that writes it") from None


def column_numpy(column: Any, f: FeatureSpec, where: Path) -> np.ndarray:
    """A (possibly nested-list) arrow column of fixed-shape values -> (n, *shape) numpy of the feature's dtype."""
    import pyarrow as pa

    array = column.combine_chunks()
    if isinstance(array, pa.ExtensionArray):
        array = array.storage
    n = len(array)
    while pa.types.is_list(array.type) or pa.types.is_fixed_size_list(array.type) or pa.types.is_large_list(array.type):
        array = array.flatten()
    values = array.to_numpy(zero_copy_only=False)
    if values.size != n * int(np.prod(f.shape)):
        raise DatasetError(f"{where}: column '{f.key}' holds {values.size} values for {n} frames of shape {f.shape}")
    shape = f.shape if f.shape != (1,) else ()
    return values.astype(np.dtype(f.dtype), copy=False).reshape(n, *shape)

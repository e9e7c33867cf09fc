"""Reading a project dataset back: LeRobot offline (decoded with PyAV), and its per-episode metadata rows."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pipeline.data.hf_features import linear_features
from pipeline.data.lerobot_writer import EPISODES_META
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths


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

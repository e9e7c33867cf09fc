"""Reading a project dataset back: LeRobot offline (decoded with PyAV), and its per-episode metadata rows."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pipeline.data.lerobot_writer import EPISODES_META
from pipeline.paths import DatasetPaths


def open_dataset(paths: DatasetPaths) -> Any:
    """The `LeRobotDataset` a previous stage wrote, offline, decoded with PyAV."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(paths.repo_id, root=paths.root, video_backend="pyav")


def episode_rows(root: str | Path) -> list[dict[str, Any]]:
    """The per-episode metadata rows (source, success, params, events...) of a dexcopilot dataset."""
    return [json.loads(line) for line in (Path(root) / EPISODES_META).read_text().splitlines() if line.strip()]

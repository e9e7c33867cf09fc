"""Publishing a collection: staged episodes -> a LeRobot dataset that is validated before it replaces the old one."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.schema import DatasetSchema
from pipeline.data.validate import validate_dataset
from pipeline.paths import DatasetPaths


def publish_dataset(
    store: EpisodeStore, paths: DatasetPaths, schema: DatasetSchema, fps: int, card_info: Mapping[str, Any],
    progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Write every staged episode as the dataset at `paths.root`, validate it beside the old one, and
    only then move it into place; returns the validation summary (for the stage's metrics)."""
    summary: dict[str, Any] = {}

    def check(built: Path) -> None:
        summary.update(validate_dataset(built, paths.repo_id, schema, fps=fps))

    write_lerobot_dataset(store, paths.root, paths.repo_id, schema, fps=fps, card_info=card_info, progress=progress, check=check)
    summary["dataset"] = str(paths.root)
    return summary

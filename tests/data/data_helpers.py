"""Synthetic staged episodes for the data layer tests: random arrays of the schema's shapes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.schema import DatasetSchema, Source

REPO_ID = "dexcopilot/hand_demos_test"
CARD = {"description": "Synthetic hand demos for the data layer tests.", "params": {"n_controller": 3, "n_teleop": 2}}
# Staged out of order and with a gap: the dataset must follow index order, not arrival order.
EPISODES = ((3, "teleop", 31), (0, "controller", 24), (7, "teleop", 40), (1, "controller", 20), (4, "controller", 33))
CONTROLLER_PARAMS = {"gains": [1.0, 2.0], "target_force_n": 1.5}
TELEOP_PARAMS = {"operator": "simulated", "noise": 0.1}
TASKS = {"controller": "grasp the red mug", "teleop": "pick up the blue bottle"}


def synthetic_frames(schema: DatasetSchema, n: int, source: int, seed: int) -> dict[str, np.ndarray]:
    """Random arrays of the schema's shapes, (n, *shape); sparse raw taxels like a real contact patch."""
    gen = np.random.default_rng(seed)
    frames: dict[str, np.ndarray] = {}
    for f in schema.features:
        if f.key.endswith("_source"):
            frames[f.key] = np.full((n, 1), source, dtype=np.int64)
        else:
            frames[f.key] = gen.normal(size=(n, *f.shape)).astype(np.float32)
    if "observation.tactile.raw" in frames:
        frames["observation.tactile.raw"][:, :, :3] = 0.0  # most taxels read zero
    return frames


def episode_meta(index: int, source: str) -> EpisodeMeta:
    return EpisodeMeta(
        index=index, source=source, task=TASKS[source], object_name=f"object_{index}", seed=1000 + index,
        success=index % 3 != 0, signals={"grasped": True, "lift_m": 0.01 * index},
        params=CONTROLLER_PARAMS | {"close_speed": 0.5 + index} if source == "controller" else TELEOP_PARAMS,
    )  # fmt: skip


def stage(root: Path, schema: DatasetSchema, episodes: tuple[tuple[int, str, int], ...] = EPISODES) -> EpisodeStore:
    """A store at `root` holding `episodes` ((index, source, n_frames), ...), put in the given order."""
    store = EpisodeStore(root, schema)
    for index, source, n in episodes:
        store.put(episode_meta(index, source), synthetic_frames(schema, n, Source.parse(source), seed=index))
    return store

"""LeRobot frames with their future action chunk, built from an in-memory copy of the action column.

The result equals `LeRobotDataset(..., delta_timestamps={"action": [k / fps for k in deltas]})` sample for
sample (indices clamped to the episode, `action_is_pad` where they fall outside it), but LeRobot answers
that delta query by decoding every column of every row of the chunk: images and tactile taxels H times
over, about 10-70 ms a sample here. Reading the frame alone and indexing a (frames, action_dim) array
is 5-20x faster. Observation deltas are not handled: use LeRobot's delta_timestamps for those policies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION


class ActionChunkDataset(torch.utils.data.Dataset):
    """Wrap a LeRobotDataset opened without delta_timestamps; add `action` (H, A) and `action_is_pad` (H,)."""

    def __init__(self, dataset: LeRobotDataset, action_deltas: Sequence[int]) -> None:
        if dataset.delta_timestamps is not None:
            raise ValueError(
                "open the LeRobotDataset without delta_timestamps; this wrapper builds the chunks"
            )
        self.dataset = dataset
        table = dataset.hf_dataset.data
        self.actions = torch.from_numpy(
            np.asarray(table.column(ACTION).to_pylist(), dtype=np.float32)
        )  # (N, A)
        absolute = np.asarray(table.column("index").to_pylist(), dtype=np.int64)  # (N,)
        episode = np.asarray(table.column("episode_index").to_pylist(), dtype=np.int64)
        starts = np.asarray(dataset.meta.episodes["dataset_from_index"], dtype=np.int64)[episode]
        ends = np.asarray(dataset.meta.episodes["dataset_to_index"], dtype=np.int64)[episode]
        wanted = absolute[:, None] + np.asarray(action_deltas, dtype=np.int64)[None, :]  # (N, H) absolute
        self.is_pad = torch.from_numpy((wanted < starts[:, None]) | (wanted >= ends[:, None]))
        clamped = np.clip(wanted, starts[:, None], ends[:, None] - 1)
        to_relative = dataset.absolute_to_relative_idx
        if to_relative is not None:
            clamped = np.vectorize(to_relative.__getitem__, otypes=[np.int64])(clamped)
        self.rows = torch.from_numpy(clamped)  # (N, H) rows of `actions`

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, idx: int) -> dict[str, Any]:
        item = self.dataset[idx]
        item[ACTION] = self.actions[self.rows[idx]]
        item[f"{ACTION}_is_pad"] = self.is_pad[idx]
        return item

    @property
    def absolute_to_relative_idx(self) -> dict[int, int] | None:
        return self.dataset.absolute_to_relative_idx

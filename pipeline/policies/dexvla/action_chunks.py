"""LeRobot frames with their future action chunk, built from an in-memory copy of the action column.

The result equals `LeRobotDataset(..., delta_timestamps={"action": [k / fps for k in deltas]})` sample for
sample (indices clamped to the episode, `action_is_pad` where they fall outside it), but LeRobot answers
that delta query by decoding every column of every row of the chunk: images and tactile taxels H times
over, about 10-70 ms a sample here. Reading the frame alone and indexing a (frames, action_dim) array
is 5-20x faster. Observation deltas are not handled: use LeRobot's delta_timestamps for those policies.

`CachedChunkDataset` goes further and never calls LeRobot per sample: the columns a policy reads are
held in memory and images come from a frame cache (decoded once per dataset version,
`pipeline.policies.frame_cache`) or, for a frozen vision encoder, its cached image tokens.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION

from .features import image_tokens_key

ROW_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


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


def column_array(table: pa.Table, key: str) -> np.ndarray:
    """A fixed-shape column of a LeRobot parquet table as one (N, *shape) numpy array (no per-row Python)."""
    values = table.column(key).combine_chunks()
    shape: list[int] = []  # per-row shape, one entry per list level
    while True:
        if isinstance(values, pa.ExtensionArray):  # HF's ArrayND features wrap nested lists
            values = values.storage
        if not (pa.types.is_list(values.type) or pa.types.is_large_list(values.type) or pa.types.is_fixed_size_list(values.type)):
            break
        n = len(values)
        values = values.flatten()
        shape.append(len(values) // n if n else 0)
    return np.array(values.to_numpy(zero_copy_only=False)).reshape(len(table), *shape)


class CachedChunkDataset(ActionChunkDataset):
    """ActionChunkDataset's samples for the `keys` a policy reads, with no LeRobot call per sample.

    keys: the observation features to return (images among them). images: camera key -> (total_frames,
    H, W, 3) uint8 rows by absolute frame index (a FrameCache); an image comes out (3, H, W) float32 in
    [0, 1], exactly as LeRobot returns it. tokens: camera key -> (total_frames, V, n_tokens, D) float32
    frozen-encoder tokens of V views; such a camera gives `observation.image_tokens.<camera>` (n_tokens, D)
    instead of its image, view 0 (the recorded frame) or, with `random_view`, a view drawn per sample.
    Each item also has `index`, `episode_index`, `frame_index`, `timestamp`, `task_index` and `task`.
    """

    def __init__(
        self,
        dataset: LeRobotDataset,
        action_deltas: Sequence[int],
        keys: Sequence[str],
        images: Mapping[str, np.ndarray] | None = None,
        tokens: Mapping[str, np.ndarray] | None = None,
        random_view: bool = False,
    ) -> None:
        super().__init__(dataset, action_deltas)
        images, tokens = dict(images or {}), dict(tokens or {})
        table = dataset.hf_dataset.data
        cameras = set(dataset.meta.camera_keys)
        self.columns = {k: torch.from_numpy(column_array(table, k)) for k in ROW_COLUMNS}
        self.image_keys = [k for k in keys if k in cameras and k not in tokens]
        self.token_keys = [k for k in keys if k in tokens]
        for k in self.image_keys:
            if k not in images:
                raise KeyError(f"no cached frames for camera {k!r}; the frame cache has {sorted(images)}")
        for k in keys:
            if k not in cameras:
                self.columns[k] = torch.from_numpy(column_array(table, k))
        self.state_keys = [k for k in keys if k not in cameras]
        self.images, self.tokens, self.random_view = images, tokens, random_view
        self.tasks = list(dataset.meta.tasks.index)

    def __getitem__(self, idx: int) -> dict[str, Any]:
        item: dict[str, Any] = {k: self.columns[k][idx] for k in (*ROW_COLUMNS, *self.state_keys)}
        frame = int(item["index"])
        for k in self.image_keys:
            item[k] = torch.from_numpy(np.array(self.images[k][frame])).permute(2, 0, 1).type(torch.float32) / 255
        for k in self.token_keys:
            views = self.tokens[k]
            view = int(torch.randint(0, views.shape[1], ())) if self.random_view else 0
            item[image_tokens_key(k)] = torch.from_numpy(np.array(views[frame, view]))
        item["task"] = self.tasks[int(item["task_index"])]
        item[ACTION] = self.actions[self.rows[idx]]
        item[f"{ACTION}_is_pad"] = self.is_pad[idx]
        return item

"""Hand-copilot training data as numpy arrays: the frame features the tactile autoencoder and the LSTM read.

The tactile autoencoder and the vision-free LSTM train on plain arrays (one row per 30 Hz frame, with
its episode index); `HandFrames.from_lerobot` is the thin adapter from a LeRobot v3 dataset. Splits are
always by whole episode, so held-out numbers never see a frame of a training episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from pipeline.errors import DatasetError, DexcopilotError
from pipeline.seeding import rng

# Feature keys of the data contract (ARCHITECTURE.md, "Data contracts"); the tactile ones are spelled as in
# pipeline/policies/dexvla/features.py, which this module does not import (it pulls in all of LeRobot).
OBS_STATE = "observation.state"  # (12,) float32, rad: hand joint positions q^hand
OBS_EFFORT = "observation.effort"  # (12,) float32, N m: hand joint torques tau^hand
OBS_TACTILE_RAW = "observation.tactile.raw"  # (5, 10, 12, 3) float32, N: [normal, shear_1, shear_2] per taxel
OBS_TACTILE_FORCE = "observation.tactile.force"  # (5, 3) float32, N: resultant per fingertip, f^{tac-f}
OBS_TACTILE_LATENT = "observation.tactile.latent"  # (5, 128) float32: autoencoder latents, f^{tac-s}
ACTION = "action"  # (12,) float32, rad: hand joint targets

N_HAND_JOINTS = 12
N_FINGERTIPS = 5
TAXEL_ROWS = 10  # proximal -> distal
TAXEL_COLS = 12  # across the pad
TAXEL_AXES = 3  # normal, shear_1, shear_2
TAXEL_SHAPE = (N_FINGERTIPS, TAXEL_ROWS, TAXEL_COLS, TAXEL_AXES)


class InputShapeError(DexcopilotError, ValueError):
    """An array handed to a hand-copilot model or trainer has the wrong shape; the message names the expected one."""


def check_trailing_shape(name: str, shape: Sequence[int], expected: Sequence[int], meaning: str) -> None:
    """Raise InputShapeError unless `shape` ends with `expected` (leading batch dims are free)."""
    shape, expected = tuple(shape), tuple(expected)
    if len(shape) < len(expected) or shape[len(shape) - len(expected) :] != expected:
        raise InputShapeError(
            f"{name} has shape {shape}; expected (..., {', '.join(map(str, expected))}): {meaning}"
        )


_FIELD_KEYS = {
    "state": OBS_STATE,
    "effort": OBS_EFFORT,
    "tactile_raw": OBS_TACTILE_RAW,
    "tactile_force": OBS_TACTILE_FORCE,
    "action": ACTION,
}
_FIELD_SHAPES: dict[str, tuple[int, ...]] = {
    "state": (N_HAND_JOINTS,),
    "effort": (N_HAND_JOINTS,),
    "tactile_raw": TAXEL_SHAPE,
    "tactile_force": (N_FINGERTIPS, 3),
    "action": (N_HAND_JOINTS,),
}


@dataclass(frozen=True)
class HandFrames:
    """N frames in episode order (frames of one episode contiguous, in time order); absent features are None.

    episode_index: (N,) int64. state: (N, 12) rad. effort: (N, 12) N m. tactile_raw: (N, 5, 10, 12, 3) N.
    tactile_force: (N, 5, 3) N. action: (N, 12) rad. All float arrays are float32.
    """

    episode_index: np.ndarray
    state: np.ndarray | None = None
    effort: np.ndarray | None = None
    tactile_raw: np.ndarray | None = None
    tactile_force: np.ndarray | None = None
    action: np.ndarray | None = None

    def __post_init__(self) -> None:
        ep = np.asarray(self.episode_index)
        if ep.ndim != 1:
            raise InputShapeError(f"episode_index has shape {ep.shape}; expected (N,) episode ids, one per frame")
        object.__setattr__(self, "episode_index", ep.astype(np.int64))
        for name, expected in _FIELD_SHAPES.items():
            value = getattr(self, name)
            if value is None:
                continue
            value = np.asarray(value, dtype=np.float32)
            if value.shape != (len(ep), *expected):
                raise InputShapeError(
                    f"{name} has shape {value.shape}; expected {(len(ep), *expected)} "
                    f"({len(ep)} frames x {_FIELD_KEYS[name]} {expected})"
                )
            object.__setattr__(self, name, value)
        # An episode id that reappears after another episode means frames are out of order.
        starts = np.flatnonzero(np.diff(ep)) + 1
        if len(np.unique(ep[np.r_[0, starts]] if len(ep) else ep)) != len(starts) + (len(ep) > 0):
            raise DatasetError("HandFrames: frames of one episode must be contiguous; sort by episode and frame")

    def __len__(self) -> int:
        return len(self.episode_index)

    @property
    def episodes(self) -> np.ndarray:
        """(E,) the distinct episode ids, in order of appearance."""
        return self.episode_index[np.sort(np.unique(self.episode_index, return_index=True)[1])]

    def require(self, *names: str) -> None:
        """Raise DatasetError naming the dataset keys a trainer needs that these frames lack."""
        missing = [_FIELD_KEYS[n] for n in names if getattr(self, n) is None]
        if missing:
            raise DatasetError(f"hand frames lack {missing}; build them from a dataset that records these features")

    def select(self, mask: np.ndarray) -> HandFrames:
        """The frames where the (N,) boolean `mask` is true (whole episodes keep their order)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return HandFrames(**{k: (None if v is None else v[mask]) for k, v in values.items()})

    @classmethod
    def from_lerobot(cls, dataset: Any, features: Sequence[str] | None = None) -> HandFrames:
        """Read a LeRobot dataset's frames into arrays (`features`: field names; None = all it has).

        `dataset` is a `lerobot.datasets.lerobot_dataset.LeRobotDataset`; frames are sorted by
        (episode_index, frame_index).
        """
        names = list(_FIELD_KEYS) if features is None else list(features)
        unknown = sorted(set(names) - set(_FIELD_KEYS))
        if unknown:
            raise DatasetError(f"unknown hand-frame features {unknown}; choose from {list(_FIELD_KEYS)}")
        have = set(dataset.hf_dataset.column_names)
        if features is None:
            names = [n for n in names if _FIELD_KEYS[n] in have]
        else:
            missing = [_FIELD_KEYS[n] for n in names if _FIELD_KEYS[n] not in have]
            if missing:
                raise DatasetError(f"dataset lacks {missing}; it has {sorted(have)}")
        columns = ["episode_index", "frame_index", *(_FIELD_KEYS[n] for n in names)]
        table = dataset.hf_dataset.with_format("numpy", columns=columns)[:]
        order = np.lexsort((table["frame_index"], table["episode_index"]))
        return cls(
            episode_index=table["episode_index"][order],
            **{n: table[_FIELD_KEYS[n]][order] for n in names},
        )


def split_by_episode(
    episode_index: np.ndarray, val_fraction: float, seed: int, stream: str
) -> tuple[np.ndarray, np.ndarray]:
    """Hold out round(val_fraction * E) whole episodes (at least one), drawn from the named seed stream.

    episode_index: (N,) -> (train_mask, val_mask), both (N,) bool. val_fraction 0 gives an empty val set.
    """
    episodes = np.unique(episode_index)
    if not 0.0 <= val_fraction < 1.0:
        raise DatasetError(f"val_fraction={val_fraction} must be in [0, 1)")
    n_val = 0 if val_fraction == 0 else max(1, round(val_fraction * len(episodes)))
    if n_val >= len(episodes):
        raise DatasetError(
            f"val_fraction={val_fraction} of {len(episodes)} episodes leaves none to train on; record more episodes"
        )
    val = rng(seed, stream, "val_episodes").choice(episodes, size=n_val, replace=False)
    val_mask = np.isin(episode_index, val)
    return ~val_mask, val_mask

"""Hand-copilot training data as numpy arrays, and what the tactile autoencoder and LSTM trainers share.

Sizes (joints, fingertips, taxel grid) come from the hand's HandSpec through `HandDims`, so the same
code trains on Xhand (12 joints) and coupled6 (6 joints).

The tactile autoencoder and the vision-free LSTM train on plain arrays (one row per 30 Hz frame, with
its episode index); `HandFrames.from_lerobot` is the thin adapter from a LeRobot v3 dataset. Splits are
always by whole episode, so held-out numbers never see a frame of a training episode. Checkpoints of both
models are one torch file each, tagged with their kind and version.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pipeline.data.schema import ACTION, OBS_EFFORT, OBS_STATE, OBS_TACTILE_FORCE, OBS_TACTILE_RAW
from pipeline.errors import DatasetError, DexcopilotError
from pipeline.seeding import rng
from pipeline.sim.hands.spec import HandSpec

TAXEL_AXES = 3  # normal, shear_1, shear_2


@dataclass(frozen=True)
class HandDims:
    """The sizes a hand-copilot model is built for, read from a HandSpec (Xhand: 12 joints, 5 tips, 10 x 12)."""

    n_joints: int  # actuated hand joints (state, effort and action width)
    n_tips: int  # tactile fingertips
    rows: int  # taxel rows per pad, proximal -> distal
    cols: int  # taxel columns per pad

    @classmethod
    def of(cls, hand: HandSpec) -> HandDims:
        return cls(hand.n_actuators, len(hand.fingers), hand.pad.rows, hand.pad.cols)

    @property
    def taxel_shape(self) -> tuple[int, int, int, int]:
        """(n_tips, rows, cols, 3): one frame of raw tactile."""
        return (self.n_tips, self.rows, self.cols, TAXEL_AXES)

    @property
    def map_shape(self) -> tuple[int, int, int]:
        """(rows, cols, 3): one fingertip's taxel map."""
        return (self.rows, self.cols, TAXEL_AXES)

    def field_shapes(self) -> dict[str, tuple[int, ...]]:
        """Per-frame shape of each HandFrames field."""
        n = (self.n_joints,)
        return {"state": n, "effort": n, "tactile_raw": self.taxel_shape, "tactile_force": (self.n_tips, 3), "action": n}


class InputShapeError(DexcopilotError, ValueError):
    """An array handed to a hand-copilot model or trainer has the wrong shape; the message names the expected one."""


class CheckpointError(DexcopilotError):
    """A model file is not of the expected kind or version; retrain, or point at the right file."""


def write_checkpoint(path: str | Path, kind: str, version: int, payload: dict[str, Any]) -> Path:
    """torch.save `payload` (tensors and plain values only) tagged with its kind and version; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": kind, "version": version, **payload}, path)
    return path


def read_checkpoint(path: str | Path, kind: str, version: int) -> dict[str, Any]:
    """Load a file written by `write_checkpoint` with weights_only=True; CheckpointError if of another kind/version."""
    blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    if not isinstance(blob, dict) or blob.get("format") != kind:
        raise CheckpointError(
            f"{path} is not a {kind!r} checkpoint; point at the file its training stage wrote"
        )
    if blob.get("version") != version:
        raise CheckpointError(
            f"{path}: {kind} checkpoint version {blob.get('version')}; this code reads {version}"
        )
    return blob


def check_trailing_shape(name: str, shape: Sequence[int], expected: Sequence[int], meaning: str) -> None:
    """Raise InputShapeError unless `shape` ends with `expected` (leading batch dims are free)."""
    shape, expected = tuple(shape), tuple(expected)
    if len(shape) < len(expected) or shape[len(shape) - len(expected) :] != expected:
        raise InputShapeError(
            f"{name} has shape {shape}; expected (..., {', '.join(map(str, expected))}): {meaning}"
        )


_FIELD_KEYS = {  # HandFrames field -> dataset key
    "state": OBS_STATE,
    "effort": OBS_EFFORT,
    "tactile_raw": OBS_TACTILE_RAW,
    "tactile_force": OBS_TACTILE_FORCE,
    "action": ACTION,
}
@dataclass(frozen=True)
class HandFrames:
    """N frames in episode order (frames of one episode contiguous, in time order); absent features are None.

    For a hand of `dims` (Xhand shown): episode_index: (N,) int64. state: (N, 12) rad. effort: (N, 12)
    N m. tactile_raw: (N, 5, 10, 12, 3) N. tactile_force: (N, 5, 3) N. action: (N, 12) rad. All float
    arrays are float32.
    """

    episode_index: np.ndarray
    dims: HandDims
    state: np.ndarray | None = None
    effort: np.ndarray | None = None
    tactile_raw: np.ndarray | None = None
    tactile_force: np.ndarray | None = None
    action: np.ndarray | None = None

    def __post_init__(self) -> None:
        ep = np.asarray(self.episode_index)
        if ep.ndim != 1:
            raise InputShapeError(
                f"episode_index has shape {ep.shape}; expected (N,) episode ids, one per frame"
            )
        object.__setattr__(self, "episode_index", ep.astype(np.int64))
        for name, expected in self.dims.field_shapes().items():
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
        firsts = ep[np.r_[0, np.flatnonzero(np.diff(ep)) + 1]] if len(ep) else ep
        if len(np.unique(firsts)) != len(firsts):
            raise DatasetError(
                "HandFrames: frames of one episode must be contiguous; sort by episode and frame"
            )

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
            raise DatasetError(
                f"hand frames lack {missing}; build them from a dataset that records these features"
            )

    def select(self, mask: np.ndarray) -> HandFrames:
        """The frames where the (N,) boolean `mask` is true (whole episodes keep their order)."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "dims"}
        return HandFrames(dims=self.dims, **{k: (None if v is None else v[mask]) for k, v in values.items()})

    @classmethod
    def from_lerobot(cls, dataset: Any, dims: HandDims, features: Sequence[str] | None = None) -> HandFrames:
        """Read a LeRobot dataset's frames into arrays (`features`: field names; None = all it has).

        `dataset` is a `lerobot.datasets.lerobot_dataset.LeRobotDataset` recorded with a hand of
        `dims`; frames are sorted by (episode_index, frame_index).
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
            dims=dims,
            **{n: table[_FIELD_KEYS[n]][order] for n in names},
        )


def split_by_episode(
    episode_index: np.ndarray, val_fraction: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Hold out round(val_fraction * E) whole episodes (at least one), drawn from the seed.

    episode_index: (N,) -> (train_mask, val_mask), both (N,) bool. val_fraction 0 gives an empty val set.
    The tactile autoencoder and the LSTM draw from the same stream, so with the same seed and fraction
    they hold out the same episodes of a dataset.
    """
    episodes = np.unique(episode_index)
    if not 0.0 <= val_fraction < 1.0:
        raise DatasetError(f"val_fraction={val_fraction} must be in [0, 1)")
    n_val = 0 if val_fraction == 0 else max(1, round(val_fraction * len(episodes)))
    if n_val >= len(episodes):
        raise DatasetError(
            f"val_fraction={val_fraction} of {len(episodes)} episodes leaves none to train on; record more episodes"
        )
    val = rng(seed, "hand_copilot", "val_episodes").choice(episodes, size=n_val, replace=False)
    val_mask = np.isin(episode_index, val)
    return ~val_mask, val_mask

"""Behaviour cloning of the LSTM hand policy: windows of x_t within episodes, MSE on normalised actions."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from pipeline.config import LSTMHandConfig, LSTMHandTrainConfig
from pipeline.errors import DatasetError
from pipeline.policies.hand_data import HandFrames, split_by_episode
from pipeline.policies.lstm_hand import LSTMHandPolicy, Normalization, hand_features
from pipeline.policies.training import adamw_warmup_cosine, run_loop
from pipeline.seeding import derive_seed, rng


@dataclass
class LSTMHandResult:
    """A trained policy, its training curve (normalised MSE per epoch) and validation errors."""

    policy: LSTMHandPolicy
    curve: list[dict[str, float | int | None]]  # epoch, step, train_loss, val_loss
    val_mse: float | None  # normalised action units (each dim divided by its training std)
    val_mse_rad2: float | None  # rad^2, mean over the 12 joints
    val_mean_baseline_mse: float | None  # normalised MSE of always predicting the training mean action
    train_episodes: list[int]
    val_episodes: list[int]
    n_train_windows: int
    train_seconds: float

    def metrics(self) -> dict[str, float | int | None]:
        """A flat dict for metrics.json."""
        rmse = None if self.val_mse_rad2 is None else math.sqrt(self.val_mse_rad2)
        return {
            "val_mse": self.val_mse,
            "val_mse_rad2": self.val_mse_rad2,
            "val_rmse_rad": rmse,
            "val_mean_baseline_mse": self.val_mean_baseline_mse,
            "n_train_windows": self.n_train_windows,
            "train_seconds": round(self.train_seconds, 2),
        }


def hand_inputs(frames: HandFrames) -> np.ndarray:
    """x_t for every frame: (N, input_dim) float32 = [q_hand rad, tau_hand N m, fingertip forces N]."""
    frames.require("state", "effort", "tactile_force")
    return hand_features(frames.state, frames.effort, frames.tactile_force, frames.dims)  # type: ignore[arg-type]


def window_indices(episode_index: np.ndarray, window: int) -> np.ndarray:
    """(N,) episode ids of contiguous episodes -> (N, window) frame indices of the window ending at each frame.

    Windows never cross an episode start; there they repeat the episode's first frame (as the controller does).
    """
    n = len(episode_index)
    starts = np.r_[0, np.flatnonzero(np.diff(episode_index)) + 1] if n else np.zeros(0, dtype=np.int64)
    first = np.repeat(starts, np.diff(np.r_[starts, n]))  # (N,) index of each frame's episode start
    idx = np.arange(n)[:, None] + np.arange(1 - window, 1)[None, :]
    return np.maximum(idx, first[:, None]).astype(np.int64)


def train_lstm_hand(
    frames: HandFrames,
    model: LSTMHandConfig = LSTMHandConfig(),
    train: LSTMHandTrainConfig = LSTMHandTrainConfig(),
    progress: bool = True,
) -> LSTMHandResult:
    """Behaviour-clone the hand action from windows of x_t, with MSE on normalised actions.

    frames: needs state, effort, tactile_force and action. Whole episodes are held out for validation;
    inputs and actions are normalised with mean/std of the training frames, saved with the policy.
    Deterministic for a given seed.
    """
    frames.require("state", "effort", "tactile_force", "action")
    x, y = hand_inputs(frames), np.asarray(frames.action, dtype=np.float32)
    train_mask, val_mask = split_by_episode(frames.episode_index, train.val_fraction, train.seed)
    windows = window_indices(frames.episode_index, model.window)
    train_w, val_w = np.flatnonzero(train_mask), np.flatnonzero(val_mask)
    if len(train_w) == 0:
        raise DatasetError("no training frames for the LSTM hand policy")
    inputs, actions = Normalization.fit(x[train_mask]), Normalization.fit(y[train_mask])
    policy = LSTMHandPolicy.create(model, frames.dims, inputs, actions, derive_seed(train.seed, "lstm_hand", "init"))
    xn = torch.from_numpy((x - inputs.mean) / inputs.std)
    yn = torch.from_numpy((y - actions.mean) / actions.std)
    win = torch.from_numpy(windows)

    net = policy.net
    steps_per_epoch = math.ceil(len(train_w) / train.batch_size)
    total = steps_per_epoch * train.epochs
    opt, sched = adamw_warmup_cosine(net.parameters(), train.lr, train.weight_decay, total, train.warmup_steps, train.final_lr_fraction)
    order = rng(train.seed, "lstm_hand", "batches")
    perm = np.zeros(0, dtype=np.int64)

    def val_loss() -> float | None:
        if len(val_w) == 0:
            return None
        net.eval()
        with torch.inference_mode():
            return float(torch.mean((_predict(net, xn, win, val_w) - yn[val_w]) ** 2))

    def batch(i: int) -> torch.Tensor:
        nonlocal perm
        b = i % steps_per_epoch
        if b == 0:  # a new epoch: a new order of the training windows
            perm = order.permutation(train_w)
            net.train()
        return torch.from_numpy(perm[b * train.batch_size : (b + 1) * train.batch_size])

    def loss(rows: torch.Tensor) -> torch.Tensor:
        return torch.mean((net(xn[win[rows]]) - yn[rows]) ** 2)

    def record(step: int, train_loss: float) -> dict[str, float | int | None]:
        return {"epoch": step // steps_per_epoch, "step": step, "train_loss": train_loss, "val_loss": val_loss()}

    loop = run_loop(
        parameters=net.parameters(), optimizer=opt, scheduler=sched, steps=total, batch_fn=batch, loss_fn=loss,
        record=record, record_every=steps_per_epoch, grad_clip_norm=train.grad_clip_norm,
        torch_threads=train.torch_threads, desc="lstm_hand", progress=progress,
    )  # fmt: skip
    curve, seconds = loop.curve, loop.seconds
    net.eval()

    val_mse = val_rad2 = baseline = None
    if len(val_w):
        with torch.inference_mode():
            err = (_predict(net, xn, win, val_w) - yn[val_w]).numpy()
        val_mse = float(np.mean(err**2))
        val_rad2 = float(np.mean((err * actions.std) ** 2))
        baseline = float(np.mean(yn[val_w].numpy() ** 2))
    return LSTMHandResult(
        policy=policy,
        curve=curve,
        val_mse=val_mse,
        val_mse_rad2=val_rad2,
        val_mean_baseline_mse=baseline,
        train_episodes=sorted(int(e) for e in np.unique(frames.episode_index[train_mask])),
        val_episodes=sorted(int(e) for e in np.unique(frames.episode_index[val_mask])),
        n_train_windows=len(train_w),
        train_seconds=seconds,
    )


def _predict(net: torch.nn.Module, xn: torch.Tensor, win: torch.Tensor, rows: np.ndarray) -> torch.Tensor:
    """Normalised predictions (len(rows), n_joints) for the windows ending at `rows`, in chunks (rows non-empty)."""
    return torch.cat([net(xn[win[torch.from_numpy(rows[i : i + 4096])]]) for i in range(0, len(rows), 4096)])

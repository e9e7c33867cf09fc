"""The vision-free LSTM hand policy: a window of x_t = [q^hand, tau^hand, f^hand] in R^39 -> the 12-DoF hand action.

The paper's first copilot stage: a compact reactive expert for tactile force adaptation, trained by
behaviour cloning (see `lstm_hand_train`). `LSTMHandPolicy` is the network with the normalisation it was
trained with and saves to one file; `LSTMHandController` runs it at 30 Hz with its own history buffer.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar, overload

import numpy as np
import torch
from torch import Tensor, nn

from pipeline.policies.hand_configs import LSTMHandConfig  # noqa: F401 (re-exported)
from pipeline.errors import ConfigError
from pipeline.policies.hand_data import (
    N_FINGERTIPS,
    N_HAND_JOINTS,
    InputShapeError,
    check_trailing_shape,
    read_checkpoint,
    write_checkpoint,
)

INPUT_DIM = 2 * N_HAND_JOINTS + 3 * N_FINGERTIPS  # 39 = q^hand (12) + tau^hand (12) + f^hand (5 x 3)
ACTION_DIM = N_HAND_JOINTS
STD_FLOOR = 1e-3  # rad, N m, N: a feature that barely varies in training is not blown up at run time
CHECKPOINT_FORMAT = "dexcopilot.lstm_hand"
CHECKPOINT_VERSION = 1
X_MEANING = "x_t = [q_hand (12) rad, tau_hand (12) N m, fingertip forces (5 x 3 = 15) N]"

ArrayT = TypeVar("ArrayT", np.ndarray, Tensor)


class LSTMHandNet(nn.Module):
    """Normalised windows (B, window, 39) -> normalised hand actions (B, 12)."""

    def __init__(self, config: LSTMHandConfig) -> None:
        super().__init__()
        self.lstm = nn.LSTM(
            INPUT_DIM,
            config.hidden_size,
            config.num_layers,
            batch_first=True,
            dropout=config.dropout if config.num_layers > 1 else 0.0,
        )
        if config.head_hidden:
            self.head: nn.Module = nn.Sequential(
                nn.Linear(config.hidden_size, config.head_hidden),
                nn.GELU(),
                nn.Linear(config.head_hidden, ACTION_DIM),
            )
        else:
            self.head = nn.Linear(config.hidden_size, ACTION_DIM)

    def forward(self, x: Tensor) -> Tensor:
        out, _ = self.lstm(x)
        return self.head(out[:, -1])


@dataclass(frozen=True)
class Normalization:
    """Per-feature mean and std (float32, the feature's units); std is floored at STD_FLOOR."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, values: np.ndarray) -> Normalization:
        """(N, D) training values -> their mean and std over N."""
        v = np.asarray(values, dtype=np.float64)
        return cls(v.mean(axis=0).astype(np.float32), np.maximum(v.std(axis=0), STD_FLOOR).astype(np.float32))


def hand_features(q_hand: ArrayT, tau_hand: ArrayT, forces: ArrayT) -> ArrayT:
    """x_t from its parts: q (..., 12) rad, tau (..., 12) N m, forces (..., 5, 3) N -> (..., 39)."""
    check_trailing_shape("q_hand", tuple(q_hand.shape), (N_HAND_JOINTS,), "hand joint positions in rad")
    check_trailing_shape("tau_hand", tuple(tau_hand.shape), (N_HAND_JOINTS,), "hand joint torques in N m")
    check_trailing_shape(
        "forces", tuple(forces.shape), (N_FINGERTIPS, 3), "resultant force per fingertip in N"
    )
    flat = forces.reshape(*forces.shape[:-2], 3 * N_FINGERTIPS)
    if isinstance(q_hand, Tensor):
        return torch.cat([q_hand, tau_hand, flat], dim=-1)  # type: ignore[list-item, return-value]
    return np.concatenate([q_hand, tau_hand, flat], axis=-1).astype(np.float32)  # type: ignore[return-value]


class LSTMHandPolicy:
    """The trained LSTM with its input and action normalisation."""

    def __init__(
        self, config: LSTMHandConfig, net: LSTMHandNet, inputs: Normalization, actions: Normalization
    ) -> None:
        if inputs.mean.shape != (INPUT_DIM,) or actions.mean.shape != (ACTION_DIM,):
            raise ConfigError(
                f"normalisation must be ({INPUT_DIM},) for inputs and ({ACTION_DIM},) for actions"
            )
        self.config = config
        self.net = net.eval()
        self.inputs = inputs
        self.actions = actions

    @classmethod
    def create(
        cls, config: LSTMHandConfig, inputs: Normalization, actions: Normalization, seed: int
    ) -> LSTMHandPolicy:
        """A freshly initialised policy; weights depend only on `seed`."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            net = LSTMHandNet(config)
        return cls(config, net, inputs, actions)

    def check_windows(self, shape: tuple[int, ...]) -> None:
        """Raise InputShapeError unless `shape` is (..., window, 39)."""
        w = self.config.window
        check_trailing_shape("LSTM input", shape, (w, INPUT_DIM), f"a window of {w} frames of {X_MEANING}")

    @overload
    def predict(self, windows: np.ndarray) -> np.ndarray: ...
    @overload
    def predict(self, windows: Tensor) -> Tensor: ...
    def predict(self, windows: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Windows (..., window, 39) in physical units, newest frame last -> hand actions (..., 12) rad, float32."""
        self.check_windows(tuple(windows.shape))
        as_numpy = isinstance(windows, np.ndarray)
        x = torch.from_numpy(np.asarray(windows, dtype=np.float32)) if as_numpy else windows.to(torch.float32)
        lead = x.shape[:-2]
        mean, std = torch.from_numpy(self.inputs.mean), torch.from_numpy(self.inputs.std)
        with torch.no_grad():  # not inference_mode: returned tensors may feed a training graph downstream
            y = self.net(((x - mean) / std).reshape(-1, self.config.window, INPUT_DIM))
        y = y * torch.from_numpy(self.actions.std) + torch.from_numpy(self.actions.mean)
        y = y.reshape(*lead, ACTION_DIM)
        return y.numpy() if as_numpy else y

    def save(self, path: str | Path) -> Path:
        """Write config, weights and both normalisations to one torch file; returns the path."""
        norm = {
            f"{name}_{stat}": torch.from_numpy(getattr(getattr(self, name), stat).copy())
            for name in ("inputs", "actions")
            for stat in ("mean", "std")
        }
        payload = {"config": dataclasses.asdict(self.config), "state_dict": self.net.state_dict(), **norm}
        return write_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, payload)

    @classmethod
    def load(cls, path: str | Path) -> LSTMHandPolicy:
        """Read a file written by `save` (tensors and plain values only: loaded with weights_only)."""
        blob = read_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION)
        config = LSTMHandConfig(**blob["config"])
        net = LSTMHandNet(config)
        net.load_state_dict(blob["state_dict"])
        inputs = Normalization(blob["inputs_mean"].numpy(), blob["inputs_std"].numpy())
        actions = Normalization(blob["actions_mean"].numpy(), blob["actions_std"].numpy())
        return cls(config, net, inputs, actions)


class LSTMHandController:
    """The LSTM as a 30 Hz hand controller: keeps the last `window` frames of x_t, one action per call.

    Call `reset()` at each episode start; the first `act` then fills the window with its frame.
    """

    name = "lstm"
    inputs = "proprio_force"  # act(q_hand, tau_hand, forces): what pipeline.rollout.hand_demo.act_on passes

    def __init__(self, policy: LSTMHandPolicy) -> None:
        self.policy = policy
        cfg = policy.config
        self._buffer = np.zeros((1, cfg.window, INPUT_DIM), dtype=np.float32)  # normalised, newest last
        self._tensor = torch.from_numpy(self._buffer)  # shares memory with the buffer
        self._in_mean, self._in_std = policy.inputs.mean, policy.inputs.std
        self._act_mean, self._act_std = policy.actions.mean, policy.actions.std
        self._empty = True

    @classmethod
    def load(cls, path: str | Path) -> LSTMHandController:
        return cls(LSTMHandPolicy.load(path))

    def reset(self) -> None:
        """Forget the history: the next call starts a new episode."""
        self._empty = True

    def act(self, q_hand: np.ndarray, tau_hand: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """q_hand (12,) rad, tau_hand (12,) N m, forces (5, 3) or (15,) N -> hand joint targets (12,) float32 rad."""
        forces = np.asarray(forces, dtype=np.float32)
        if forces.shape == (3 * N_FINGERTIPS,):
            forces = forces.reshape(N_FINGERTIPS, 3)
        expected = {"q_hand": (N_HAND_JOINTS,), "tau_hand": (N_HAND_JOINTS,), "forces": (N_FINGERTIPS, 3)}
        for name, value in (("q_hand", q_hand), ("tau_hand", tau_hand), ("forces", forces)):
            if np.shape(value) != expected[name]:
                raise InputShapeError(
                    f"{name} has shape {np.shape(value)}; expected {expected[name]} for one frame of {X_MEANING}"
                )
        x = hand_features(np.asarray(q_hand, np.float32), np.asarray(tau_hand, np.float32), forces)
        x = (x - self._in_mean) / self._in_std
        if self._empty:
            self._buffer[0] = x  # pad by repeating the first frame, as in training
            self._empty = False
        else:
            self._buffer[0, :-1] = self._buffer[0, 1:]
            self._buffer[0, -1] = x
        with torch.inference_mode():
            y = self.policy.net(self._tensor)[0].numpy()
        return (y * self._act_std + self._act_mean).astype(np.float32)

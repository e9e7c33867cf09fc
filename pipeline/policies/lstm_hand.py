"""The vision-free LSTM hand policy: a window of x_t = [q^hand, tau^hand, f^hand] -> the hand action.

For Xhand x_t is in R^39 (12 joints, 12 torques, 5 x 3 forces) and the action 12-DoF; the sizes come
from the hand (`HandDims`), so coupled6 gives R^27 -> 6. The paper's first copilot stage: a compact
reactive expert for tactile force adaptation, trained by behaviour cloning (see `lstm_hand_train`).
`LSTMHandPolicy` is the network with the normalisation it was trained with and saves to one file;
`LSTMHandController` runs it at 30 Hz with its own history buffer (a HandPolicy, registry name `lstm`).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar, overload

import numpy as np
import torch
from torch import Tensor, nn

from pipeline.config import LSTMHandConfig
from pipeline.errors import ConfigError
from pipeline.policies.hand_data import (
    HandDims,
    InputShapeError,
    check_trailing_shape,
    read_checkpoint,
    write_checkpoint,
)
from pipeline.sim.hands.spec import HandSpec

STD_FLOOR = 1e-3  # rad, N m, N: a feature that barely varies in training is not blown up at run time
CHECKPOINT_FORMAT = "dexcopilot.lstm_hand"
CHECKPOINT_VERSION = 2  # 2: the hand's sizes are stored with the weights


def input_dim(dims: HandDims) -> int:
    """Width of x_t: q^hand (n) + tau^hand (n) + f^hand (tips x 3); 39 for Xhand."""
    return 2 * dims.n_joints + 3 * dims.n_tips


def x_meaning(dims: HandDims) -> str:
    n, k = dims.n_joints, dims.n_tips
    return f"x_t = [q_hand ({n}) rad, tau_hand ({n}) N m, fingertip forces ({k} x 3 = {3 * k}) N]"

ArrayT = TypeVar("ArrayT", np.ndarray, Tensor)


class LSTMHandNet(nn.Module):
    """Normalised windows (B, window, input_dim) -> normalised hand actions (B, action_dim)."""

    def __init__(self, config: LSTMHandConfig, dims: HandDims) -> None:
        super().__init__()
        action_dim = dims.n_joints
        self.lstm = nn.LSTM(
            input_dim(dims),
            config.hidden_size,
            config.num_layers,
            batch_first=True,
            dropout=config.dropout if config.num_layers > 1 else 0.0,
        )
        if config.head_hidden:
            self.head: nn.Module = nn.Sequential(
                nn.Linear(config.hidden_size, config.head_hidden),
                nn.GELU(),
                nn.Linear(config.head_hidden, action_dim),
            )
        else:
            self.head = nn.Linear(config.hidden_size, action_dim)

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


def hand_features(q_hand: ArrayT, tau_hand: ArrayT, forces: ArrayT, dims: HandDims) -> ArrayT:
    """x_t from its parts: q (..., n) rad, tau (..., n) N m, forces (..., tips, 3) N -> (..., input_dim)."""
    n, k = dims.n_joints, dims.n_tips
    check_trailing_shape("q_hand", tuple(q_hand.shape), (n,), "hand joint positions in rad")
    check_trailing_shape("tau_hand", tuple(tau_hand.shape), (n,), "hand joint torques in N m")
    check_trailing_shape("forces", tuple(forces.shape), (k, 3), "resultant force per fingertip in N")
    flat = forces.reshape(*forces.shape[:-2], 3 * k)
    if isinstance(q_hand, Tensor):
        return torch.cat([q_hand, tau_hand, flat], dim=-1)  # type: ignore[list-item, return-value]
    return np.concatenate([q_hand, tau_hand, flat], axis=-1).astype(np.float32)  # type: ignore[return-value]


class LSTMHandPolicy:
    """The trained LSTM with its input and action normalisation."""

    def __init__(
        self, config: LSTMHandConfig, dims: HandDims, net: LSTMHandNet, inputs: Normalization, actions: Normalization
    ) -> None:
        if inputs.mean.shape != (input_dim(dims),) or actions.mean.shape != (dims.n_joints,):
            raise ConfigError(
                f"normalisation must be ({input_dim(dims)},) for inputs and ({dims.n_joints},) for actions"
            )
        self.config, self.dims = config, dims
        self.net = net.eval()
        self.inputs = inputs
        self.actions = actions

    @classmethod
    def create(
        cls, config: LSTMHandConfig, dims: HandDims, inputs: Normalization, actions: Normalization, seed: int
    ) -> LSTMHandPolicy:
        """A freshly initialised policy; weights depend only on `seed`."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            net = LSTMHandNet(config, dims)
        return cls(config, dims, net, inputs, actions)

    def check_windows(self, shape: tuple[int, ...]) -> None:
        """Raise InputShapeError unless `shape` is (..., window, input_dim)."""
        w, d = self.config.window, input_dim(self.dims)
        check_trailing_shape("LSTM input", shape, (w, d), f"a window of {w} frames of {x_meaning(self.dims)}")

    @overload
    def predict(self, windows: np.ndarray) -> np.ndarray: ...
    @overload
    def predict(self, windows: Tensor) -> Tensor: ...
    def predict(self, windows: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Windows (..., window, input_dim) in physical units, newest frame last -> actions (..., n) rad, float32."""
        self.check_windows(tuple(windows.shape))
        as_numpy = isinstance(windows, np.ndarray)
        x = torch.from_numpy(np.asarray(windows, dtype=np.float32)) if as_numpy else windows.to(torch.float32)
        lead = x.shape[:-2]
        mean, std = torch.from_numpy(self.inputs.mean), torch.from_numpy(self.inputs.std)
        with torch.no_grad():  # not inference_mode: returned tensors may feed a training graph downstream
            y = self.net(((x - mean) / std).reshape(-1, self.config.window, input_dim(self.dims)))
        y = y * torch.from_numpy(self.actions.std) + torch.from_numpy(self.actions.mean)
        y = y.reshape(*lead, self.dims.n_joints)
        return y.numpy() if as_numpy else y

    def save(self, path: str | Path) -> Path:
        """Write config, weights and both normalisations to one torch file; returns the path."""
        norm = {
            f"{name}_{stat}": torch.from_numpy(getattr(getattr(self, name), stat).copy())
            for name in ("inputs", "actions")
            for stat in ("mean", "std")
        }
        payload = {
            "config": dataclasses.asdict(self.config), "dims": dataclasses.asdict(self.dims),
            "state_dict": self.net.state_dict(), **norm,
        }  # fmt: skip
        return write_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, payload)

    @classmethod
    def load(cls, path: str | Path) -> LSTMHandPolicy:
        """Read a file written by `save` (tensors and plain values only: loaded with weights_only)."""
        blob = read_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION)
        config, dims = LSTMHandConfig(**blob["config"]), HandDims(**blob["dims"])
        net = LSTMHandNet(config, dims)
        net.load_state_dict(blob["state_dict"])
        inputs = Normalization(blob["inputs_mean"].numpy(), blob["inputs_std"].numpy())
        actions = Normalization(blob["actions_mean"].numpy(), blob["actions_std"].numpy())
        return cls(config, dims, net, inputs, actions)


class LSTMHandController:
    """The LSTM as a 30 Hz HandPolicy: keeps the last `window` frames of x_t, one action per `act(obs)`.

    Reads `hand_qpos`, `hand_effort` and `tactile_force`. Call `reset()` at each grasp start; the first
    `act` then fills the window with its frame.
    """

    name = "lstm"

    def __init__(self, policy: LSTMHandPolicy) -> None:
        self.policy = policy
        cfg, self.dims = policy.config, policy.dims
        self._buffer = np.zeros((1, cfg.window, input_dim(self.dims)), dtype=np.float32)  # normalised, newest last
        self._tensor = torch.from_numpy(self._buffer)  # shares memory with the buffer
        self._in_mean, self._in_std = policy.inputs.mean, policy.inputs.std
        self._act_mean, self._act_std = policy.actions.mean, policy.actions.std
        self._empty = True

    @classmethod
    def load(cls, path: str | Path) -> LSTMHandController:
        return cls(LSTMHandPolicy.load(path))

    def reset(self, seed: int | None = None) -> None:
        """Forget the history: the next call starts a new episode (the network draws nothing random)."""
        self._empty = True

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """Hand joint targets (n,) float32 rad from the observation's q, tau and fingertip forces."""
        return self.step(obs["hand_qpos"], obs["hand_effort"], obs["tactile_force"])

    def step(self, q_hand: np.ndarray, tau_hand: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """q_hand (n,) rad, tau_hand (n,) N m, forces (tips, 3) or (3 tips,) N -> hand joint targets (n,) float32 rad."""
        n, k = self.dims.n_joints, self.dims.n_tips
        forces = np.asarray(forces, dtype=np.float32)
        if forces.shape == (3 * k,):
            forces = forces.reshape(k, 3)
        expected = {"q_hand": (n,), "tau_hand": (n,), "forces": (k, 3)}
        for name, value in (("q_hand", q_hand), ("tau_hand", tau_hand), ("forces", forces)):
            if np.shape(value) != expected[name]:
                raise InputShapeError(
                    f"{name} has shape {np.shape(value)}; expected {expected[name]} for one frame of {x_meaning(self.dims)}"
                )
        x = hand_features(np.asarray(q_hand, np.float32), np.asarray(tau_hand, np.float32), forces, self.dims)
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


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int) -> LSTMHandPolicy:
    return LSTMHandPolicy.load(path)


def make_policy(hand: HandSpec, dt: float, seed: int = 0, checkpoint: str | Path | None = None) -> LSTMHandController:
    """Registry factory (`lstm`): a controller around the checkpoint, which is loaded once per process
    (reloaded when the file changes); its sizes must be `hand`'s."""
    if checkpoint is None:
        raise ConfigError("the lstm hand policy needs `checkpoint`: the models/lstm_hand/policy.pt its stage wrote")
    path = Path(checkpoint)
    if not path.is_file():
        raise ConfigError(f"{path}: no LSTM hand policy checkpoint; run the lstm_hand stage (dvc repro lstm_hand)")
    policy = _load_cached(str(path.resolve()), path.stat().st_mtime_ns)
    if policy.dims != HandDims.of(hand):
        raise ConfigError(f"{path} was trained for a hand of {policy.dims}; this hand ({hand.name}) is {HandDims.of(hand)}")
    return LSTMHandController(policy)

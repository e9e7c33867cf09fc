"""A privileged-state arm-hand policy: the reference that separates learning the task from learning to see it.

An MLP from x = [observation.state (arm | hand joints), the object's pose when the episode starts (7),
the target region (centre x, y, half-size)] to a chunk of `chunk` actions ([arm | hand] joint targets),
behaviour-cloned with MSE on normalised actions from the same demonstrations as the VLA. It executes
`n_action_steps` of each chunk and plans again, as DexVLA does. The privileged part of x comes from
the simulator (`privileged_inputs`), never from images, and it reads no camera: a rollout renders
nothing for it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from pipeline.errors import ConfigError, DatasetError
from pipeline.policies.lstm_hand import Normalization
from pipeline.policies.training import adamw_warmup_cosine, run_loop
from pipeline.seeding import derive_seed, rng

PRIVILEGED_DIM = 10  # object pose (x, y, z, qw, qx, qy, qz) at the start, target region (x, y, half-size)
MODEL_FILE, CONFIG_FILE = "model.pt", "config.json"


@dataclass(frozen=True)
class StatePolicyConfig:
    hidden: int = 512
    layers: int = 3
    chunk: int = 16  # actions predicted per plan (DexVLA's chunk_size)
    n_action_steps: int = 8  # of them executed before planning again (DexVLA's)
    steps: int = 2000
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    eval_every: int = 200
    torch_threads: int = 1


def privileged_inputs(object_pose: np.ndarray, target_region: Sequence[float] | None) -> np.ndarray:
    """(10,) the object's (7,) pose and the target region (x, y, half-size; zeros when the scene has none)."""
    target = np.zeros(3) if target_region is None else np.asarray(target_region, dtype=np.float64)
    return np.concatenate([np.asarray(object_pose, dtype=np.float64).reshape(7), target.reshape(3)]).astype(np.float32)


def chunk_targets(actions: np.ndarray, episode_index: np.ndarray, chunk: int) -> np.ndarray:
    """(N, A) actions of contiguous episodes -> (N, chunk, A): the actions from each frame on, the
    episode's last action repeated past its end."""
    n = len(actions)
    ends = np.r_[np.flatnonzero(np.diff(episode_index)) + 1, n]
    last = np.repeat(ends - 1, np.diff(np.r_[0, ends]))  # (N,) index of each frame's episode end
    idx = np.minimum(np.arange(n)[:, None] + np.arange(chunk)[None, :], last[:, None])
    return actions[idx]


class StateMLP(nn.Module):
    def __init__(self, in_dim: int, action_dim: int, cfg: StatePolicyConfig) -> None:
        super().__init__()
        dims = [in_dim, *([cfg.hidden] * cfg.layers)]
        layers: list[nn.Module] = []
        for a, b in zip(dims[:-1], dims[1:]):
            layers += [nn.Linear(a, b), nn.GELU()]
        self.net = nn.Sequential(*layers, nn.Linear(dims[-1], cfg.chunk * action_dim))
        self.chunk, self.action_dim = cfg.chunk, action_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).view(-1, self.chunk, self.action_dim)


@dataclass
class StatePolicyResult:
    out_dir: Path
    curve: list[dict[str, Any]]
    val_loss: float | None  # best validation MSE, normalised action units (the kept checkpoint's)
    steps: int
    train_seconds: float
    samples_per_s: float


def train_state_policy(
    state: np.ndarray, privileged: np.ndarray, actions: np.ndarray, episode_index: np.ndarray, val_episodes: Sequence[int],
    cfg: StatePolicyConfig, seed: int, out_dir: str | Path, progress: bool = True,
) -> StatePolicyResult:  # fmt: skip
    """Behaviour-clone chunks of actions from x = [state | privileged] (per frame, episodes contiguous);
    `val_episodes` are held out, and the checkpoint with the best validation loss is kept in `out_dir`."""
    x = np.concatenate([state, privileged], axis=1).astype(np.float32)
    y = chunk_targets(np.asarray(actions, dtype=np.float32), episode_index, cfg.chunk)
    val = np.isin(episode_index, list(val_episodes))
    train_rows, val_rows = np.flatnonzero(~val), np.flatnonzero(val)
    if len(train_rows) == 0:
        raise DatasetError("no training frames for the privileged-state policy (every episode held out?)")
    xs, ys = Normalization.fit(x[~val]), Normalization.fit(actions[~val])
    xn, yn = torch.from_numpy((x - xs.mean) / xs.std), torch.from_numpy((y - ys.mean) / ys.std)
    torch.manual_seed(derive_seed(seed, "state_policy", "init"))
    net = StateMLP(x.shape[1], actions.shape[1], cfg)
    opt, sched = adamw_warmup_cosine(net.parameters(), cfg.lr, cfg.weight_decay, cfg.steps, cfg.warmup_steps, 0.05)
    order, best = rng(seed, "state_policy", "batches"), {"val": math.inf, "state": None}

    def val_loss() -> float | None:
        if len(val_rows) == 0:
            return None
        net.eval()
        with torch.inference_mode():
            loss = float(torch.mean((net(xn[val_rows]) - yn[val_rows]) ** 2))
        net.train()
        if loss < best["val"]:
            best.update(val=loss, state={k: v.clone() for k, v in net.state_dict().items()})
        return loss

    def batch(i: int) -> torch.Tensor:
        return torch.from_numpy(order.choice(train_rows, size=min(cfg.batch_size, len(train_rows)), replace=False))

    def loss(rows: torch.Tensor) -> torch.Tensor:
        return torch.mean((net(xn[rows]) - yn[rows]) ** 2)

    def record(step: int, train_loss: float) -> dict[str, Any]:
        return {"step": step, "train_loss": train_loss, "val_loss": val_loss()}

    loop = run_loop(parameters=net.parameters(), optimizer=opt, scheduler=sched, steps=cfg.steps, batch_fn=batch, loss_fn=loss,
                    record=record, record_every=cfg.eval_every, torch_threads=cfg.torch_threads, desc="state policy",
                    progress=progress)  # fmt: skip
    if best["state"] is not None:
        net.load_state_dict(best["state"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.save({"model": net.state_dict(), "x_mean": xs.mean, "x_std": xs.std, "y_mean": ys.mean, "y_std": ys.std}, out / MODEL_FILE)
    (out / CONFIG_FILE).write_text(json.dumps({"config": asdict(cfg), "in_dim": int(x.shape[1]), "action_dim": int(actions.shape[1])}, indent=1))
    return StatePolicyResult(out, loop.curve, None if best["val"] == math.inf else best["val"], cfg.steps, loop.seconds,
                             loop.samples / max(loop.seconds, 1e-9))  # fmt: skip


class StatePolicy:
    """The trained policy stepping on env observations, shaped like `LeRobotPolicy` (ArmView / HandView
    share one). `privileged`: `privileged_inputs` of this trial, read once at its start."""

    def __init__(self, path: str | Path, privileged: np.ndarray) -> None:
        p = Path(path)
        if not (p / CONFIG_FILE).is_file():
            raise ConfigError(f"{p}: not a privileged-state policy folder (no {CONFIG_FILE})")
        meta = json.loads((p / CONFIG_FILE).read_text())
        self.cfg = StatePolicyConfig(**meta["config"])
        saved = torch.load(p / MODEL_FILE, weights_only=False)
        self.net = StateMLP(meta["in_dim"], meta["action_dim"], self.cfg)
        self.net.load_state_dict(saved["model"])
        self.net.eval()
        self.x_mean, self.x_std, self.y_mean, self.y_std = (saved[k] for k in ("x_mean", "x_std", "y_mean", "y_std"))
        self.action_dim = int(meta["action_dim"])
        self.privileged = np.asarray(privileged, dtype=np.float32).reshape(PRIVILEGED_DIM)
        self._queue: list[np.ndarray] = []
        self._last: tuple[int, np.ndarray] | None = None

    def reset(self, seed: int | None = None) -> None:
        self._queue, self._last = [], None

    def reads_observation(self) -> bool:
        return False  # joints and simulator state only: nothing to render

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The (A,) action for this observation (computed once per observation object)."""
        if self._last is not None and self._last[0] == id(obs):
            return self._last[1]
        if not self._queue:
            x = np.concatenate([obs["arm_qpos"], obs["hand_qpos"], self.privileged]).astype(np.float32)
            with torch.inference_mode():
                chunk = self.net(torch.from_numpy((x - self.x_mean) / self.x_std)[None])[0].numpy()
            self._queue = list(chunk[: self.cfg.n_action_steps] * self.y_std + self.y_mean)
        out = self._queue.pop(0).astype(np.float64)
        self._last = (id(obs), out)
        return out

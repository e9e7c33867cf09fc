"""A privileged-state arm-hand policy: the reference that separates learning the task from learning to see it.

An MLP from relative, current simulator state to a chunk of `chunk` actions ([arm in an action space |
hand joint targets]), behaviour-cloned with MSE on normalised actions from the same sessions as the VLA.
It executes `n_action_steps` of each chunk and plans again, as DexVLA does. Its inputs
(`privileged_features`) are what an operator sees, expressed from the hand: the object from the hand
(world and hand frame) and its orientation in the hand frame, the target region from the object and
from the hand, the hand's and the object's heights, the hand's orientation, the object's size, the
hand's joints and efforts (a closing or holding hand), and how far the arm's command leads its measured
pose (`observation.ee_command_offset`: a policy of command increments must know where it has sent the
arm). Nothing absolute about the arm's joints: a policy given them learns to continue the joint path
and ignores the object. The object pose and the target region come from the simulator, never from
images; it reads no camera, so a rollout renders nothing for it.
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

from pipeline.control.action_space import check_space
from pipeline.data.recording import command_offset
from pipeline.errors import ConfigError, DatasetError
from pipeline.policies.lstm_hand import Normalization
from pipeline.policies.training import adamw_warmup_cosine, run_loop
from pipeline.seeding import derive_seed, rng

MODEL_FILE, CONFIG_FILE = "model.pt", "config.json"
FEATURES = 3 + 3 + 6 + 4 + 2 + 6 + 3 + 6  # + 2 x n_hand joints/efforts


@dataclass(frozen=True)
class StatePolicyConfig:
    hidden: int = 512
    layers: int = 3
    chunk: int = 16  # actions predicted per plan (DexVLA's chunk_size)
    n_action_steps: int = 8  # of them executed before planning again (DexVLA's)
    steps: int = 3000
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    eval_every: int = 250
    torch_threads: int = 1


def _rotations(quat: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions [w, x, y, z] -> (n, 3, 3) rotation matrices."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)  # fmt: skip


def privileged_features(
    ee_pose: np.ndarray, object_pose: np.ndarray, target_region: np.ndarray, hand_qpos: np.ndarray, hand_effort: np.ndarray,
    object_size: np.ndarray, ee_command_offset: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """(n, FEATURES + 2 n_hand) float32 inputs from n frames: hand pose (n, 7), object pose (n, 7), target region
    (n, 3: x, y, half-size), hand joints and efforts (n, n_hand), object size (n, 3), command offset (n, 6)."""
    e, o = np.asarray(ee_pose, dtype=np.float64), np.asarray(object_pose, dtype=np.float64)
    r = np.asarray(target_region, dtype=np.float64)
    Re, Ro = _rotations(e[:, 3:]), _rotations(o[:, 3:])
    d = o[:, :3] - e[:, :3]
    in_hand = np.einsum("nji,nj->ni", Re, d)  # R_e^T d
    rel = np.einsum("nji,njk->nik", Re, Ro)  # R_e^T R_o
    parts = [
        d, in_hand, rel[:, :, :2].transpose(0, 2, 1).reshape(len(e), 6),
        r[:, :2] - o[:, :2], r[:, :2] - e[:, :2], np.stack([e[:, 2], o[:, 2]], axis=1),
        Re[:, :, :2].transpose(0, 2, 1).reshape(len(e), 6), np.asarray(object_size, dtype=np.float64),
        np.asarray(ee_command_offset, dtype=np.float64), np.asarray(hand_qpos, dtype=np.float64), np.asarray(hand_effort, dtype=np.float64),
    ]  # fmt: skip
    return np.concatenate(parts, axis=1).astype(np.float32)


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
    features: np.ndarray, actions: np.ndarray, episode_index: np.ndarray, val_episodes: Sequence[int], space: str, action_names: Sequence[str],
    cfg: StatePolicyConfig, seed: int, out_dir: str | Path, progress: bool = True,
) -> StatePolicyResult:  # fmt: skip
    """Behaviour-clone chunks of `actions` ([arm in `space` | hand], named `action_names`) from
    `privileged_features` (per frame, episodes contiguous); `val_episodes` are held out, and the weights
    at the best validation loss are kept in `out_dir` (the last ones without held-out episodes)."""
    check_space(space)
    x = np.asarray(features, dtype=np.float32)
    y = chunk_targets(np.asarray(actions, dtype=np.float32), episode_index, cfg.chunk)
    val = np.isin(episode_index, list(val_episodes))
    train_rows, val_rows = np.flatnonzero(~val), np.flatnonzero(val)
    if len(train_rows) == 0:
        raise DatasetError("no training frames for the privileged-state policy (every episode held out?)")
    xs, ys = Normalization.fit(x[~val]), Normalization.fit(np.asarray(actions, dtype=np.float32)[~val])
    xn, yn = torch.from_numpy((x - xs.mean) / xs.std), torch.from_numpy((y - ys.mean) / ys.std)
    torch.manual_seed(derive_seed(seed, "state_policy", "init"))
    net = StateMLP(x.shape[1], y.shape[2], cfg)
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
                    record=record, record_every=cfg.eval_every, torch_threads=cfg.torch_threads, desc=f"state policy ({space})",
                    progress=progress)  # fmt: skip
    if best["state"] is not None:
        net.load_state_dict(best["state"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.save({"model": net.state_dict(), "x_mean": xs.mean, "x_std": xs.std, "y_mean": ys.mean, "y_std": ys.std}, out / MODEL_FILE)
    meta = {"config": asdict(cfg), "in_dim": int(x.shape[1]), "action_dim": int(y.shape[2]), "action_space": space, "action_names": list(action_names)}
    (out / CONFIG_FILE).write_text(json.dumps(meta, indent=1))
    return StatePolicyResult(out, loop.curve, None if best["val"] == math.inf else best["val"], cfg.steps, loop.seconds,
                             loop.samples / max(loop.seconds, 1e-9))  # fmt: skip


class StatePolicy:
    """The trained policy stepping on env observations, shaped like `LeRobotPolicy` (ArmView / HandView
    share one). `target_region` (x, y, half-size) and `object_size` (3,) of this trial, from the simulator."""

    def __init__(self, path: str | Path, target_region: Sequence[float], object_size: Sequence[float]) -> None:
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
        self.action_dim, self.action_space = int(meta["action_dim"]), str(meta["action_space"])
        self.action_names = list(meta["action_names"])
        self.region = np.asarray(target_region, dtype=np.float64).reshape(1, 3)
        self.size = np.asarray(object_size, dtype=np.float64).reshape(1, 3)
        self._queue: list[np.ndarray] = []
        self._last: tuple[Mapping[str, np.ndarray], np.ndarray] | None = None  # the observation itself: an id could be reused

    def reset(self, seed: int | None = None) -> None:
        self._queue, self._last = [], None

    def reads_observation(self) -> bool:
        return False  # simulator state only: nothing to render

    def features(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        offset = command_offset(obs["ee_pose"], obs["ee_command"])[None]
        return privileged_features(obs["ee_pose"][None], obs["object_pose"][None], self.region, obs["hand_qpos"][None], obs["hand_effort"][None],
                                   self.size, offset)  # fmt: skip

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The (A,) action for this observation (computed once per observation object)."""
        if self._last is not None and self._last[0] is obs:
            return self._last[1]
        if not self._queue:
            with torch.inference_mode():
                chunk = self.net(torch.from_numpy((self.features(obs) - self.x_mean) / self.x_std))[0].numpy()
            self._queue = list(chunk[: self.cfg.n_action_steps] * self.y_std + self.y_mean)
        out = self._queue.pop(0).astype(np.float64)
        self._last = (obs, out)
        return out

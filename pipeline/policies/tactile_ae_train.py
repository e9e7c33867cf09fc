"""Training the tactile autoencoder: contact-weighted sampling, a split by episode, reconstruction metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from pipeline.config import TactileAEConfig, TactileAETrainConfig
from pipeline.errors import DatasetError
from pipeline.policies.hand_data import TAXEL_AXES, InputShapeError, check_trailing_shape, split_by_episode
from pipeline.policies.tactile_ae import MapShape, TactileEncoder
from pipeline.policies.training import adamw_warmup_cosine, run_loop
from pipeline.seeding import derive_seed, rng

_CHUNK = 8192  # maps per pass when scanning a recording


@dataclass(frozen=True)
class ReconstructionMetrics:
    """Reconstruction error over a set of taxel maps, per taxel component, in newtons squared.

    variance_n2 is the error of always predicting the set's mean map, so fvu = mse_n2 / variance_n2 is the
    fraction of variance unexplained (1 - R^2): 0 is perfect, 1 is no better than the mean map.
    """

    n_maps: int
    mse_n2: float
    variance_n2: float
    fvu: float
    fvu_by_axis: tuple[float, float, float]  # [normal, shear_1, shear_2]


@dataclass
class TactileAEResult:
    """A trained encoder, its training curve (normalised units) and held-out metrics (newtons)."""

    encoder: TactileEncoder
    curve: list[dict[str, float | int | None]]  # step, train_loss, val_loss
    held_out_contact: ReconstructionMetrics | None  # None when nothing is held out
    held_out_all: ReconstructionMetrics | None
    train_episodes: list[int]
    val_episodes: list[int]
    n_train_maps: int
    n_train_contact_maps: int
    train_seconds: float

    def metrics(self) -> dict[str, float | int]:
        """A flat dict for metrics.json."""
        out: dict[str, float | int] = {
            "n_train_maps": self.n_train_maps,
            "n_train_contact_maps": self.n_train_contact_maps,
            "train_seconds": round(self.train_seconds, 2),
        }
        for name, m in (("held_out_contact", self.held_out_contact), ("held_out_all", self.held_out_all)):
            if m is not None:
                out |= {f"{name}_n_maps": m.n_maps, f"{name}_mse_n2": m.mse_n2, f"{name}_fvu": m.fvu}
                axes = zip(("normal", "shear1", "shear2"), m.fvu_by_axis, strict=True)
                out |= {f"{name}_fvu_{axis}": v for axis, v in axes}
        return out


def contact_mask(maps: np.ndarray, threshold_n: float) -> np.ndarray:
    """(..., rows, cols, 3) newtons -> (...,) bool: some taxel component exceeds threshold_n in magnitude."""
    if maps.ndim < 3 or maps.shape[-1] != TAXEL_AXES:
        raise InputShapeError(f"taxel maps have shape {maps.shape}; expected (..., rows, cols, 3): one fingertip's taxels in newtons")
    flat = maps.reshape(-1, math.prod(maps.shape[-3:]))
    out = np.concatenate(
        [np.abs(flat[i : i + _CHUNK]).max(axis=1) > threshold_n for i in range(0, len(flat), _CHUNK)]
    )
    return out.reshape(maps.shape[:-3])


def contact_rms(maps: np.ndarray) -> np.ndarray:
    """(M, rows, cols, 3) newtons -> (3,) RMS of each axis over all their taxels; an axis that is all zero gets 1 N."""
    sq = np.zeros(TAXEL_AXES)
    for i in range(0, len(maps), _CHUNK):
        sq += np.square(maps[i : i + _CHUNK], dtype=np.float64).sum(axis=(0, 1, 2))
    rms = np.sqrt(sq / max(1, len(maps) * maps.shape[1] * maps.shape[2]))
    return np.where(rms > 0, np.maximum(rms, 1e-3 * rms.max()), 1.0).astype(np.float32)


def reconstruction_metrics(encoder: TactileEncoder, maps: np.ndarray) -> ReconstructionMetrics | None:
    """Score `encoder` on (M, rows, cols, 3) maps in newtons; None for an empty set."""
    if len(maps) == 0:
        return None
    sse = np.zeros(TAXEL_AXES)
    total = np.zeros(encoder.map_shape)
    total_sq = np.zeros(encoder.map_shape)
    for i in range(0, len(maps), _CHUNK):
        x = maps[i : i + _CHUNK].astype(np.float64)
        sse += np.square(encoder.reconstruct(maps[i : i + _CHUNK]) - x).sum(axis=(0, 1, 2))
        total += x.sum(axis=0)
        total_sq += np.square(x).sum(axis=0)
    sst = (total_sq - total**2 / len(maps)).sum(axis=(0, 1))  # (3,) squared error of the mean map
    n = len(maps) * math.prod(encoder.map_shape)
    by_axis = tuple(float(e / s) if s > 0 else float("nan") for e, s in zip(sse, sst, strict=True))
    return ReconstructionMetrics(
        n_maps=len(maps),
        mse_n2=float(sse.sum() / n),
        variance_n2=float(sst.sum() / n),
        fvu=float(sse.sum() / sst.sum()) if sst.sum() > 0 else float("nan"),
        fvu_by_axis=by_axis,  # type: ignore[arg-type]
    )


def train_tactile_ae(
    raw: np.ndarray,
    episode_index: np.ndarray,
    model: TactileAEConfig = TactileAEConfig(),
    train: TactileAETrainConfig = TactileAETrainConfig(),
    progress: bool = True,
) -> TactileAEResult:
    """Train the shared fingertip autoencoder on raw tactile frames.

    raw: (N, tips, rows, cols, 3) float32 newtons, `observation.tactile.raw` (Xhand: (N, 5, 10, 12, 3));
    episode_index: (N,) episode ids. Whole episodes are held out (train.val_fraction); held-out metrics
    are reported on contact maps and on all maps. Deterministic for a given seed.
    """
    if raw.ndim != 5:
        raise InputShapeError(f"raw tactile has shape {raw.shape}; expected (frames, tips, rows, cols, 3) in N")
    check_trailing_shape("raw tactile", raw.shape, (TAXEL_AXES,), "frames x tips x rows x cols x 3 N")
    if len(raw) != len(episode_index):
        raise DatasetError(
            f"raw tactile {raw.shape} needs one episode index per frame, got {len(episode_index)}"
        )
    map_shape: MapShape = tuple(raw.shape[2:])  # type: ignore[assignment]
    train_frames, val_frames = split_by_episode(np.asarray(episode_index), train.val_fraction, train.seed)
    maps = raw.reshape(-1, *map_shape)  # fingertips share the autoencoder: each map is one sample
    n_tips = raw.shape[1]
    train_maps, val_maps = np.repeat(train_frames, n_tips), np.repeat(val_frames, n_tips)
    touching = contact_mask(maps, train.contact_threshold_n)
    contact_idx = np.flatnonzero(train_maps & touching)
    empty_idx = np.flatnonzero(train_maps & ~touching)
    if len(contact_idx) == 0:
        raise DatasetError("no training frame has a contact map; the autoencoder would learn nothing")

    encoder = TactileEncoder.create(
        model, map_shape, contact_rms(maps[contact_idx]), derive_seed(train.seed, "tactile_ae", "init")
    )
    net = encoder.model
    opt, sched = adamw_warmup_cosine(net.parameters(), train.lr, train.weight_decay, train.steps, train.warmup_steps, train.final_lr_fraction)
    draw = rng(train.seed, "tactile_ae", "batches")
    n_empty = round(train.batch_size * train.empty_fraction) if len(empty_idx) else 0
    contact_order, cursor = draw.permutation(contact_idx), 0

    val_contact = np.flatnonzero(val_maps & touching)
    val_empty = np.flatnonzero(val_maps & ~touching)
    pick = rng(train.seed, "tactile_ae", "eval_sample")
    val_contact_s = np.sort(pick.permutation(val_contact)[: train.max_eval_maps])
    val_empty_s = np.sort(pick.permutation(val_empty)[: max(1, train.max_eval_maps // 4)])

    def val_loss() -> float | None:
        """Held-out loss with the training batches' contact/empty mix, so the two curves compare."""
        if len(val_contact_s) == 0:
            return None
        e = train.empty_fraction if len(val_empty_s) else 0.0
        losses = [_normalised_mse(encoder, maps[s]) if len(s) else 0.0 for s in (val_contact_s, val_empty_s)]
        return (1 - e) * losses[0] + e * losses[1]

    def batch(i: int) -> torch.Tensor:
        nonlocal contact_order, cursor
        need = train.batch_size - n_empty
        picked = []
        while need > 0:  # contact maps in shuffled passes, so every one is seen each pass
            if cursor == len(contact_order):
                contact_order, cursor = draw.permutation(contact_idx), 0
            take = contact_order[cursor : cursor + need]
            picked.append(take)
            cursor += len(take)
            need -= len(take)
        if n_empty:
            picked.append(draw.choice(empty_idx, size=n_empty))
        return encoder.to_model_maps(torch.from_numpy(maps[np.concatenate(picked)]))

    def loss(x: torch.Tensor) -> torch.Tensor:
        net.train()
        recon, _ = net(x)
        return torch.mean((recon - x) ** 2)

    def record(step: int, train_loss: float) -> dict[str, float | int | None]:
        net.eval()
        return {"step": step, "train_loss": train_loss, "val_loss": val_loss()}

    loop = run_loop(
        parameters=net.parameters(), optimizer=opt, scheduler=sched, steps=train.steps, batch_fn=batch, loss_fn=loss,
        record=record, record_every=train.eval_every, torch_threads=train.torch_threads, desc="tactile_ae",
        progress=progress,
    )  # fmt: skip
    curve, seconds = loop.curve, loop.seconds
    net.eval()
    episodes = np.asarray(episode_index)
    return TactileAEResult(
        encoder=encoder,
        curve=curve,
        held_out_contact=reconstruction_metrics(encoder, maps[val_contact]),
        held_out_all=reconstruction_metrics(encoder, maps[np.flatnonzero(val_maps)]),
        train_episodes=sorted(int(e) for e in np.unique(episodes[train_frames])),
        val_episodes=sorted(int(e) for e in np.unique(episodes[val_frames])),
        n_train_maps=int(train_maps.sum()),
        n_train_contact_maps=len(contact_idx),
        train_seconds=seconds,
    )


def _normalised_mse(encoder: TactileEncoder, maps: np.ndarray) -> float:
    """Mean squared error in the network's normalised units over (M, 10, 12, 3) maps."""
    with torch.inference_mode():
        x = encoder.to_model_maps(torch.from_numpy(np.ascontiguousarray(maps)))
        return float(torch.mean((encoder.model(x)[0] - x) ** 2))

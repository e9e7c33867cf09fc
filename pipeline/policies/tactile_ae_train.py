"""Training the tactile autoencoder: contact-weighted sampling, a split by episode, reconstruction metrics."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from pipeline.policies.hand_configs import TactileAETrainConfig  # noqa: F401 (re-exported)
from pipeline.errors import DatasetError
from pipeline.policies.hand_data import (
    TAXEL_AXES,
    TAXEL_SHAPE,
    check_trailing_shape,
    split_by_episode,
    warmup_cosine,
)
from pipeline.policies.tactile_ae import MAP_SHAPE, TactileAEConfig, TactileEncoder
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
    """(..., 10, 12, 3) newtons -> (...,) bool: some taxel component exceeds threshold_n in magnitude."""
    check_trailing_shape("taxel maps", maps.shape, MAP_SHAPE, "one fingertip's taxels in newtons")
    flat = maps.reshape(-1, math.prod(MAP_SHAPE))
    out = np.concatenate(
        [np.abs(flat[i : i + _CHUNK]).max(axis=1) > threshold_n for i in range(0, len(flat), _CHUNK)]
    )
    return out.reshape(maps.shape[: maps.ndim - len(MAP_SHAPE)])


def contact_rms(maps: np.ndarray) -> np.ndarray:
    """(M, 10, 12, 3) newtons -> (3,) RMS of each axis over all their taxels; an axis that is all zero gets 1 N."""
    sq = np.zeros(TAXEL_AXES)
    for i in range(0, len(maps), _CHUNK):
        sq += np.square(maps[i : i + _CHUNK], dtype=np.float64).sum(axis=(0, 1, 2))
    rms = np.sqrt(sq / max(1, len(maps) * MAP_SHAPE[0] * MAP_SHAPE[1]))
    return np.where(rms > 0, np.maximum(rms, 1e-3 * rms.max()), 1.0).astype(np.float32)


def reconstruction_metrics(encoder: TactileEncoder, maps: np.ndarray) -> ReconstructionMetrics | None:
    """Score `encoder` on (M, 10, 12, 3) maps in newtons; None for an empty set."""
    if len(maps) == 0:
        return None
    sse = np.zeros(TAXEL_AXES)
    total = np.zeros(MAP_SHAPE)
    total_sq = np.zeros(MAP_SHAPE)
    for i in range(0, len(maps), _CHUNK):
        x = maps[i : i + _CHUNK].astype(np.float64)
        sse += np.square(encoder.reconstruct(maps[i : i + _CHUNK]) - x).sum(axis=(0, 1, 2))
        total += x.sum(axis=0)
        total_sq += np.square(x).sum(axis=0)
    sst = (total_sq - total**2 / len(maps)).sum(axis=(0, 1))  # (3,) squared error of the mean map
    n = len(maps) * math.prod(MAP_SHAPE)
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

    raw: (N, 5, 10, 12, 3) float32 newtons, `observation.tactile.raw`; episode_index: (N,) episode ids.
    Whole episodes are held out (train.val_fraction); held-out metrics are reported on contact maps and on
    all maps. Deterministic for a given seed.
    """
    check_trailing_shape("raw tactile", raw.shape, TAXEL_SHAPE, "frames x 5 fingertips x 10 x 12 x 3 N")
    if raw.ndim != 5 or len(raw) != len(episode_index):
        raise DatasetError(
            f"raw tactile {raw.shape} needs one episode index per frame, got {len(episode_index)}"
        )
    train_frames, val_frames = split_by_episode(np.asarray(episode_index), train.val_fraction, train.seed)
    maps = raw.reshape(-1, *MAP_SHAPE)  # fingertips share the autoencoder: each map is one sample
    n_tips = TAXEL_SHAPE[0]
    train_maps, val_maps = np.repeat(train_frames, n_tips), np.repeat(val_frames, n_tips)
    touching = contact_mask(maps, train.contact_threshold_n)
    contact_idx = np.flatnonzero(train_maps & touching)
    empty_idx = np.flatnonzero(train_maps & ~touching)
    if len(contact_idx) == 0:
        raise DatasetError("no training frame has a contact map; the autoencoder would learn nothing")

    encoder = TactileEncoder.create(
        model, contact_rms(maps[contact_idx]), derive_seed(train.seed, "tactile_ae", "init")
    )
    net = encoder.model
    opt = torch.optim.AdamW(net.parameters(), lr=train.lr, weight_decay=train.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: warmup_cosine(s, train.steps, train.warmup_steps, train.final_lr_fraction)
    )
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

    curve: list[dict[str, float | int | None]] = []
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(train.torch_threads)
    start = time.perf_counter()
    try:
        running, seen = 0.0, 0
        bar = tqdm(range(1, train.steps + 1), desc="tactile_ae", disable=not progress, dynamic_ncols=True)
        for step in bar:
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
            batch = encoder.to_model_maps(torch.from_numpy(maps[np.concatenate(picked)]))
            net.train()
            recon, _ = net(batch)
            loss = torch.mean((recon - batch) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            running, seen = running + loss.item(), seen + 1
            if step % train.eval_every == 0 or step == train.steps:
                net.eval()
                curve.append({"step": step, "train_loss": running / seen, "val_loss": val_loss()})
                running, seen = 0.0, 0
                bar.set_postfix(train=f"{curve[-1]['train_loss']:.4f}", val=curve[-1]["val_loss"])
        bar.close()
    finally:
        torch.set_num_threads(previous_threads)
    seconds = time.perf_counter() - start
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

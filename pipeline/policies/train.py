"""The one training entry point for LeRobot policies: seeded, resumable, validated on held-out episodes, SFT."""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from lerobot.common.train_utils import load_training_state, save_training_state, update_last_checkpoint
from lerobot.configs import PreTrainedConfig
from lerobot.datasets import EpisodeAwareSampler, compute_sampler_state
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.optim import AdamWConfig
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.collate import lerobot_collate_fn
from lerobot.utils.constants import CHECKPOINTS_DIR, LAST_CHECKPOINT_LINK, PRETRAINED_MODEL_DIR
from lerobot.utils.random_utils import set_seed
from safetensors.torch import load_model

import pipeline.policies.dexvla  # noqa: F401  (registers the dexvla policy type)
from pipeline.artifacts import read_curve, write_curve, write_json
from pipeline.data.hf_features import linear_features
from pipeline.data.read import camera_keys
from pipeline.data.schema import OBS_TACTILE_LATENT
from pipeline.errors import ConfigError
from pipeline.policies.dexvla.action_chunks import ActionChunkDataset, CachedChunkDataset
from pipeline.policies.dexvla.finetune import InitReport, init_from_base
from pipeline.policies.frame_cache import FrameCache
from pipeline.policies.tactile_dataset import featurised_with
from pipeline.policies.tactile_features import TactileLatentStep, find_step, with_step
from pipeline.policies.training import run_loop
from pipeline.seeding import rng

logger = logging.getLogger(__name__)
CURVE_FILE = "train_curve.csv"
SUMMARY_FILE = "train_summary.json"
CURVE_COLUMNS = ("step", "train_loss", "val_loss", "lr")
KEEP = ("last", "best_val")
BEST_DIR = "best_val"  # the weights at the lowest validation loss so far (keep="best_val")


@dataclass
class TrainResult:
    """Where a run left its model and what it measured. `init` says what came from the base checkpoint."""

    out_dir: Path
    pretrained_dir: Path
    steps: int
    train_loss: float
    val_loss: float | None
    samples_per_s: float  # wall clock, data loading included
    compute_samples_per_s: float  # forward, backward and optimiser step only
    data_path: str  # decode, frame_cache or image_tokens (see DataPath)
    train_episodes: list[int]
    val_episodes: list[int]
    init: InitReport | None


def split_episodes(
    n_episodes: int, val_episodes: int | Sequence[int], seed: int
) -> tuple[list[int], list[int]]:
    """Hold out whole episodes: `val_episodes` is a count (drawn from the seed) or explicit episode indices."""
    if isinstance(val_episodes, int):
        if not 0 <= val_episodes < n_episodes:
            raise ConfigError(f"val_episodes={val_episodes} must leave training episodes out of {n_episodes}")
        val = sorted(
            int(i) for i in rng(seed, "val_episodes").choice(n_episodes, size=val_episodes, replace=False)
        )
    else:
        val = sorted({int(i) for i in val_episodes})
        if any(not 0 <= i < n_episodes for i in val) or len(val) >= n_episodes:
            raise ConfigError(
                f"val_episodes={val} must be episode indices in [0, {n_episodes}) leaving some to train on"
            )
    return [i for i in range(n_episodes) if i not in set(val)], val


@dataclass
class DataPath:
    """How samples are read: `decode` (LeRobot decodes images per sample), `frame_cache` (decoded once,
    memory-mapped) or `image_tokens` (a frozen encoder's tokens, computed once). keys: features the policy reads."""

    name: str
    keys: list[str]
    images: dict[str, Any]
    tokens: dict[str, Any]
    cache_folder: str | None = None
    cache_seconds: float = 0.0  # spent building or opening the caches in this run


def _chunked(cfg: PreTrainedConfig) -> bool:
    return cfg.observation_delta_indices is None and cfg.reward_delta_indices is None and bool(cfg.action_delta_indices)


def data_path(
    policy: PreTrainedPolicy, root: Path, frame_cache: bool | str | Path, seed: int, progress: bool
) -> DataPath:
    """Decide how `policy` reads the dataset at `root`, building the frame (and token) caches it needs."""
    keys = list(policy.config.input_features)
    known = camera_keys(root)
    cameras = [k for k in keys if k in known]
    if frame_cache is False or not cameras or not _chunked(policy.config):
        return DataPath("decode", keys, {}, {})
    t0 = time.perf_counter()
    frames = FrameCache.open(root, cameras, None if frame_cache is True else frame_cache, progress)
    cache_tokens = getattr(policy, "cache_image_tokens", None)
    tokens = cache_tokens(frames.arrays, frames.folder, seed, progress) if cache_tokens is not None else {}
    name = "image_tokens" if tokens else "frame_cache"
    return DataPath(name, keys, frames.arrays, tokens, str(frames.folder), time.perf_counter() - t0)


def _open(
    repo_id: str, root: Path, episodes: list[int], cfg: PreTrainedConfig, data: DataPath | None = None,
    train: bool = True,
) -> LeRobotDataset | ActionChunkDataset:  # fmt: skip
    """The episodes as training samples: action chunks built in memory when only actions have deltas;
    read from the caches of `data` when it has them (random token views for training only)."""
    if _chunked(cfg):
        frames = LeRobotDataset(repo_id, root=root, episodes=episodes, video_backend="pyav")
        if data is not None and data.name != "decode":
            return CachedChunkDataset(frames, cfg.action_delta_indices, data.keys, data.images, data.tokens, random_view=train)
        return ActionChunkDataset(frames, cfg.action_delta_indices)
    deltas = resolve_delta_timestamps(cfg, LeRobotDatasetMetadata(repo_id, root=root))
    return LeRobotDataset(
        repo_id, root=root, episodes=episodes, delta_timestamps=deltas, video_backend="pyav"
    )


def _batches(loader: torch.utils.data.DataLoader) -> Iterator[dict[str, Any]]:
    while True:  # each pass advances the sampler's epoch
        yield from loader


@torch.no_grad()
def _validate(
    policy: PreTrainedPolicy, preprocessor: Any, loader: Any, seed: int, max_batches: int | None
) -> float:
    """Mean loss over held-out frames with fixed noise and flow times, leaving the training RNG untouched."""
    policy.eval()
    total, count = 0.0, 0
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for i, batch in enumerate(loader):
            if max_batches is not None and i >= max_batches:
                break
            per_sample, _ = policy.forward(preprocessor(batch), reduction="none")
            total += float(per_sample.sum())
            count += per_sample.numel()
    policy.train()
    return total / max(count, 1)


def _optimizer(optim_cfg: Any, params: Any, device: str | None) -> torch.optim.Optimizer:
    """The preset's optimiser; AdamW on the CPU as torch's fused kernel (the same update, ~15 % of a step less)."""
    if type(optim_cfg) is AdamWConfig and torch.device(device or "cpu").type == "cpu":
        return torch.optim.AdamW(
            params, lr=optim_cfg.lr, betas=optim_cfg.betas, eps=optim_cfg.eps, weight_decay=optim_cfg.weight_decay, fused=True
        )
    return optim_cfg.build(params)


def _latent_step(root: Path, tactile_encoder: str | Path | None) -> TactileLatentStep:
    """The tactile autoencoder step a latent-reading policy saves with it, checked against the dataset's latents."""
    step = TactileLatentStep.from_checkpoint(tactile_encoder)
    made_with = featurised_with(root)
    if made_with != step.checkpoint_sha256:
        raise ConfigError(
            f"{root}: its {OBS_TACTILE_LATENT} came from tactile autoencoder {str(made_with)[:12]}, not {tactile_encoder} "
            f"({step.checkpoint_sha256[:12]}); featurise it again (dvc repro hand_vla_features)"
        )
    return step


def _save(policy: PreTrainedPolicy, pre: Any, post: Any, directory: Path) -> None:
    policy.save_pretrained(directory)
    pre.save_pretrained(directory)
    post.save_pretrained(directory)


@linear_features()  # every dataset open below: the same Features in linear time
def train(
    policy_config: PreTrainedConfig,
    dataset: LeRobotDataset | str | Path,
    out_dir: str | Path,
    *,
    steps: int,
    batch_size: int = 32,
    seed: int = 0,
    val_episodes: int | Sequence[int] = 0,
    checkpoint_every: int = 0,
    resume: bool = False,
    init_from: str | Path | None = None,
    repo_id: str | None = None,
    log_every: int | None = None,
    val_max_batches: int | None = 8,
    num_workers: int = 0,
    progress: bool = True,
    frame_cache: bool | str | Path = True,
    keep: str = "last",
    tactile_encoder: str | Path | None = None,
    episodes: Sequence[int] | None = None,
) -> TrainResult:
    """Train a LeRobot policy (built with LeRobot's own make_policy) on a LeRobot dataset.

    Args:
        policy_config: e.g. DexVLAConfig(...); copied, its input/output features are set from the dataset.
        dataset: a LeRobotDataset, or the root folder of one (`repo_id` defaults to `local/<folder name>`).
        out_dir: receives `checkpoints/<step>/`, `pretrained_model/` (final), `train_curve.csv`
            (step, train_loss, val_loss, lr) and `train_summary.json` for DVC plots / metrics.
        steps: optimiser steps in total (a resumed run continues up to this number).
        val_episodes: episodes held out for validation: a count drawn from `seed`, or explicit indices.
        episodes: the dataset's episodes to use at all (e.g. its successful ones); None = every episode.
            Training and validation episodes are both drawn from them.
        checkpoint_every: save a resumable checkpoint every this many steps (0 = only at the end).
        resume: continue from `out_dir/checkpoints/last` (weights, optimiser, scheduler, RNG, data order).
        init_from: SFT from a base checkpoint: matching tensors load, the rest start fresh (see InitReport).
        log_every: steps between curve rows (default steps // 50); each row validates on `val_max_batches`.
        frame_cache: read images from a frame cache decoded once per dataset version (True: the default
            cache dir, or a folder) instead of decoding them per sample (False). With a DexVLA config's
            `freeze_vision`, the frozen encoder's image tokens are cached too and replace the images.
        keep: "last" (the final weights) or "best_val" (the weights at the curve row with the lowest
            validation loss: the selection rule of the hand_vla variants; needs val_episodes).
        tactile_encoder: the tactile autoencoder checkpoint, for a policy that reads
            `observation.tactile.latent`: the dataset's latents must come from it (its card says), and the
            saved preprocessor carries it so rollouts compute the same latents from raw taxels. Without
            it, a rollout must pass `tactile_encoder=` to the LeRobot slot.
    """
    if steps < 1 or batch_size < 1:
        raise ConfigError(f"steps={steps} and batch_size={batch_size} must be >= 1")
    if keep not in KEEP:
        raise ConfigError(f"keep={keep!r}; choose one of {KEEP}")
    if keep == "best_val" and not val_episodes:
        raise ConfigError("keep='best_val' selects on held-out episodes: set val_episodes")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if isinstance(dataset, LeRobotDataset):
        repo_id, root = dataset.repo_id, Path(dataset.root)
    else:
        root = Path(dataset)
        repo_id = repo_id or f"local/{root.name}"
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    pool = list(range(meta.total_episodes)) if episodes is None else sorted({int(e) for e in episodes})
    if any(not 0 <= e < meta.total_episodes for e in pool) or not pool:
        raise ConfigError(f"episodes={list(episodes or [])[:10]} must be a non-empty set of episode indices of {root} (0..{meta.total_episodes - 1})")
    if isinstance(val_episodes, int):
        picked_train, picked_val = split_episodes(len(pool), val_episodes, seed)
        train_eps, val_eps = [pool[i] for i in picked_train], [pool[i] for i in picked_val]
    else:
        train_eps, val_eps = split_episodes(meta.total_episodes, val_episodes, seed)
        train_eps = [e for e in train_eps if e in set(pool)]
    log_every = log_every or max(1, steps // 50)

    cfg = copy.deepcopy(policy_config)
    cfg.input_features, cfg.output_features, cfg.pretrained_path = {}, {}, None
    set_seed(seed)
    policy = make_policy(cfg, ds_meta=meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    if tactile_encoder is not None and OBS_TACTILE_LATENT in policy.config.input_features:
        pre = with_step(pre, _latent_step(root, tactile_encoder))
    optim_cfg = cfg.get_optimizer_preset()
    optimizer = _optimizer(optim_cfg, policy.get_optim_params(), cfg.device)
    sched_cfg = cfg.get_scheduler_preset()
    scheduler = sched_cfg.build(optimizer, steps) if sched_cfg is not None else None

    step, init = 0, None
    last = out / CHECKPOINTS_DIR / LAST_CHECKPOINT_LINK
    if resume and last.exists():
        load_model(policy, str(last / PRETRAINED_MODEL_DIR / "model.safetensors"))
        step, optimizer, scheduler = load_training_state(last, optimizer, scheduler)
        logger.info("resumed from %s at step %d", last.resolve(), step)
    else:
        if resume:
            logger.info("resume requested but %s has no checkpoint; starting at step 0", out)
        if init_from is not None:
            init = init_from_base(policy, init_from, cfg.type)
            init.to_json(out / "init_report.json")
    rows = read_curve(out / CURVE_FILE, step) if step else []

    data = data_path(policy, root, frame_cache, seed, progress)
    logger.info("data path: %s%s", data.name, f" ({data.cache_folder})" if data.cache_folder else "")
    train_ds = _open(repo_id, root, train_eps, cfg, data)
    sampler = EpisodeAwareSampler(
        meta.episodes["dataset_from_index"],
        meta.episodes["dataset_to_index"],
        episode_indices_to_use=train_eps,
        shuffle=True,
        seed=seed,
        absolute_to_relative_idx=train_ds.absolute_to_relative_idx,
    )
    if step:
        sampler.load_state_dict(compute_sampler_state(step, len(sampler), batch_size, 1))
    collate = lerobot_collate_fn if meta.has_language_columns else None
    # A generator of its own keeps the loader from drawing its base seed from the global RNG.
    loader = torch.utils.data.DataLoader(
        train_ds,
        batch_size=batch_size,
        sampler=sampler,
        num_workers=num_workers,
        collate_fn=collate,
        generator=torch.Generator().manual_seed(seed),
    )
    val_loader = None
    if val_eps:
        val_ds = _open(repo_id, root, val_eps, cfg, data, train=False)
        val_loader = torch.utils.data.DataLoader(
            val_ds, batch_size=batch_size, shuffle=False, num_workers=num_workers, collate_fn=collate
        )

    def checkpoint(at: int) -> None:
        ckpt = out / CHECKPOINTS_DIR / f"{at:06d}"
        _save(policy, pre, post, ckpt / PRETRAINED_MODEL_DIR)
        save_training_state(ckpt, at, optimizer, scheduler, num_processes=1, batch_size=batch_size)
        update_last_checkpoint(ckpt)
        write_curve(out / CURVE_FILE, rows, CURVE_COLUMNS)

    policy.train()
    batches = _batches(loader)

    def loss(batch: dict[str, Any]) -> torch.Tensor:
        return policy.forward(pre(batch))[0]

    best: dict[str, Any] = {"val_loss": math.inf, "step": None}
    best_dir = out / BEST_DIR

    def record(at: int, train_loss: float) -> dict[str, float | int | None]:
        val = _validate(policy, pre, val_loader, seed, val_max_batches) if val_loader is not None else None
        if keep == "best_val" and val is not None and val < best["val_loss"]:
            best.update(val_loss=val, step=at)
            _save(policy, pre, post, best_dir)
        return {"step": at, "train_loss": train_loss, "val_loss": val, "lr": optimizer.param_groups[0]["lr"]}

    def after(at: int) -> None:
        if checkpoint_every and at % checkpoint_every == 0 and at < steps:
            checkpoint(at)

    loop = run_loop(
        parameters=policy.parameters(), optimizer=optimizer, scheduler=scheduler, steps=steps,
        batch_fn=lambda i: next(batches), loss_fn=loss, record=record, record_every=log_every,
        grad_clip_norm=optim_cfg.grad_clip_norm, start_step=step, curve=rows,
        batch_size=lambda b: len(b["index"]), after_step=after, desc=f"train {cfg.type}", progress=progress,
    )  # fmt: skip
    step = loop.steps

    checkpoint(step)
    final_dir = out / PRETRAINED_MODEL_DIR
    if keep == "best_val" and best["step"] is not None:
        load_model(policy, str(best_dir / "model.safetensors"))  # the selected weights, for the final validation
    _save(policy, pre, post, final_dir)
    val_loss = _validate(policy, pre, val_loader, seed, None) if val_loader is not None else None
    train_loss = rows[-1]["train_loss"] if rows else math.nan
    result = TrainResult(
        out,
        final_dir,
        step,
        float(train_loss),
        val_loss,
        loop.samples_per_s,
        loop.compute_samples_per_s,
        data.name,
        train_eps,
        val_eps,
        init,
    )
    summary = {
        "policy_type": cfg.type,
        "steps": step,
        "batch_size": batch_size,
        "seed": seed,
        "train_loss": result.train_loss,
        "val_loss": val_loss,
        "samples_per_s": result.samples_per_s,
        "compute_samples_per_s": result.compute_samples_per_s,
        "data_path": data.name,
        "cache_seconds": data.cache_seconds,
        "torch_threads": torch.get_num_threads(),
        "n_parameters": sum(p.numel() for p in policy.parameters()),
        "train_episodes": train_eps,
        "val_episodes": val_eps,
        "init_from": None if init is None else init.base,
        "keep": keep,
        "kept_step": best["step"] if keep == "best_val" else step,
        "tactile_encoder_sha256": (find_step(pre).checkpoint_sha256 if find_step(pre) is not None else None),
    }
    write_json(out / SUMMARY_FILE, summary)
    return result

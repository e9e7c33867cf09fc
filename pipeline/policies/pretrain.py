"""Multi-embodiment pretraining of the base model, the project's pi0 stand-in: one DexVLA on several
LeRobot datasets (handheld and arm-hand, one per hand), each read in its own schema.

The embodiments share one action and state layout, as pi0 pads every robot to one width:
`[arm joints (6, the UR3e) | hand joints (up to 12, the Xhand)]`. A hand-only dataset fills the hand
slots (offset 6), an arm-hand one all of its dims from 0; the slots an embodiment lacks are zeros. Each
dataset is normalised with its own statistics, then padded (openpi's order: normalise, then pad); the
loss covers the whole padded vector (openpi), so the base also learns that an absent arm stays at zero.
A camera an embodiment does not have gives no tokens (pi0's image mask). Every step trains on a batch
of one embodiment, drawn with probability proportional to its training frames.

The base's `pretrained_model/` holds the policy in the padded layout and the processors of the
embodiment that fills it exactly (the arm-hand dataset of the widest hand), so it loads as that
arm-hand policy; `embodiments.json` beside it lists every embodiment's offset, dims and cameras.
"""

from __future__ import annotations

import copy
import json
import logging
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.datasets import EpisodeAwareSampler
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.collate import lerobot_collate_fn
from lerobot.utils.constants import PRETRAINED_MODEL_DIR
from lerobot.utils.feature_utils import dataset_to_policy_features
from lerobot.utils.random_utils import set_seed

from pipeline.artifacts import write_curve, write_json
from pipeline.data.hf_features import linear_features
from pipeline.data.schema import ACTION, ARM_PREFIX, HAND_PREFIX, OBS_STATE
from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy
from pipeline.policies.dexvla.action_chunks import CachedChunkDataset
from pipeline.policies.frame_cache import FrameCache
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE, SUMMARY_FILE, _batches, _optimizer, _validate, split_episodes
from pipeline.policies.training import run_loop
from pipeline.seeding import rng
from pipeline.sim.ur3e_constants import JOINTS as ARM_JOINTS

logger = logging.getLogger(__name__)
ARM_SLOTS = len(ARM_JOINTS)  # the layout's first slots: the UR3e's joints
EMBODIMENTS_FILE = "embodiments.json"


def layout_offset(action_names: Sequence[str]) -> int:
    """Where a dataset's dims start in the shared layout: 0 with arm dims (arm first), else after the arm's slots."""
    return 0 if any(n.startswith(ARM_PREFIX) for n in action_names) else ARM_SLOTS


def pad(x: torch.Tensor, offset: int, width: int) -> torch.Tensor:
    """(..., d) -> (..., width), `x` at [offset, offset + d), zeros elsewhere."""
    out = x.new_zeros(*x.shape[:-1], width)
    out[..., offset : offset + x.shape[-1]] = x
    return out


def layout_names(width: int) -> list[str]:
    """The padded action's dim names: the arm's joints, then hand slots."""
    return [f"{ARM_PREFIX}{j}" for j in ARM_JOINTS] + [f"{HAND_PREFIX}slot_{i}" for i in range(width - ARM_SLOTS)]


@dataclass
class Embodiment:
    """One dataset of the mixture, read in its own schema and padded into the shared layout."""

    root: Path
    repo_id: str
    meta: LeRobotDatasetMetadata
    offset: int
    dims: int
    cameras: list[str]
    config: DexVLAConfig  # its own features: the processors normalise with its statistics
    pre: Any = None
    post: Any = None
    train_episodes: list[int] | None = None
    val_episodes: list[int] | None = None
    train_frames: int = 0
    batches: Iterator[dict[str, Any]] | None = None
    val_loader: Any = None
    val_frames: int = 0

    @property
    def name(self) -> str:
        return self.root.name

    def prepare(self, batch: dict[str, Any], width: int) -> dict[str, Any]:
        """Normalise with its own statistics, then pad state and action into the layout."""
        out = self.pre(batch)
        for key in (OBS_STATE, ACTION):
            out[key] = pad(out[key], self.offset, width)
        return out


def _embodiment(root: str | Path, repo_id: str, base: DexVLAConfig) -> Embodiment:
    root = Path(root)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    features = dataset_to_policy_features(meta.features)
    action_names = list(meta.features[ACTION]["names"] or [])
    cameras = list(meta.camera_keys) if base.cameras is None else [c for c in meta.camera_keys if c.split(".")[-1] in base.cameras]
    cfg = copy.deepcopy(base)
    cfg.input_features = {k: ft for k, ft in features.items() if k in (*cameras, OBS_STATE)}
    cfg.output_features = {ACTION: features[ACTION]}
    cfg.allow_missing_cameras = False
    return Embodiment(root, repo_id, meta, layout_offset(action_names), int(features[ACTION].shape[0]), cameras, cfg)


@linear_features()
def pretrain(
    policy_config: DexVLAConfig, datasets: Sequence[tuple[str | Path, str]], out_dir: str | Path, *, steps: int,
    batch_size: int = 32, seed: int = 0, val_fraction: float = 0.1, log_every: int | None = None,
    val_max_batches: int | None = 4, progress: bool = True, frame_cache: bool | str | Path = True,
) -> dict[str, Any]:  # fmt: skip
    """Pretrain one DexVLA on `datasets` ((root, repo_id) pairs); write `out_dir/pretrained_model/`,
    `train_curve.csv` (step, train_loss, val_loss, lr) and `train_summary.json`. val_loss is the mean over
    embodiments weighted by their held-out frames (an embodiment of two episodes does not weigh as much as one
    of two hundred); the summary gives each embodiment's own (`val_loss_by_embodiment`).

    policy_config: the base's architecture; it must read no tactile (pi0 has none: a fine-tune's tactile
    encoders start fresh). `cameras`: None = every camera of any dataset. val_fraction: episodes held
    out per dataset. Returns the summary.
    """
    if policy_config.tactile != "none":
        raise ConfigError(f"the base model reads no tactile (tactile={policy_config.tactile!r}): fine-tunes add it")
    if steps < 1 or batch_size < 1 or not datasets:
        raise ConfigError(f"steps={steps}, batch_size={batch_size} must be >= 1 and datasets non-empty")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    set_seed(seed)
    embodiments = [_embodiment(root, repo_id, policy_config) for root, repo_id in datasets]
    width = max(e.offset + e.dims for e in embodiments)
    primary = next((e for e in embodiments if e.offset == 0 and e.dims == width), None)
    if primary is None:
        raise ConfigError(f"no dataset fills the {width}-dim layout from offset 0 (an arm-hand dataset of the widest hand)")

    cfg = copy.deepcopy(policy_config)
    cameras = {c: ft for e in embodiments for c, ft in e.config.input_features.items() if ft.type is FeatureType.VISUAL}
    cfg.input_features = {**dict(sorted(cameras.items())), OBS_STATE: PolicyFeature(FeatureType.STATE, (width,))}
    cfg.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (width,))}
    cfg.action_feature_names = layout_names(width)
    cfg.allow_missing_cameras, cfg.padded_dim, cfg.embodiment_offset = True, 0, 0
    policy = DexVLAPolicy(cfg)
    optim_cfg = cfg.get_optimizer_preset()
    optimizer = _optimizer(optim_cfg, policy.get_optim_params(), cfg.device)
    sched = cfg.get_scheduler_preset()
    scheduler = sched.build(optimizer, steps) if sched is not None else None

    t0 = time.perf_counter()
    for i, e in enumerate(embodiments):
        e.pre, e.post = make_pre_post_processors(e.config, dataset_stats=e.meta.stats)
        n = e.meta.total_episodes
        n_val = min(max(1, round(val_fraction * n)), n - 1) if val_fraction > 0 else 0  # an embodiment of one episode only trains
        e.train_episodes, e.val_episodes = split_episodes(e.meta.total_episodes, n_val, seed + i)
        frames = FrameCache.open(e.root, e.cameras, None if frame_cache is True else frame_cache, progress) if e.cameras else None
        arrays = frames.arrays if frames is not None else {}
        keys = [*e.cameras, OBS_STATE]

        def chunks(episodes: list[int], train: bool, e: Embodiment = e) -> CachedChunkDataset:
            ds = LeRobotDataset(e.repo_id, root=e.root, episodes=episodes, video_backend="pyav")
            return CachedChunkDataset(ds, cfg.action_delta_indices, keys, arrays, {}, random_view=train)

        train_ds = chunks(e.train_episodes, True)
        e.train_frames = len(train_ds)
        sampler = EpisodeAwareSampler(
            e.meta.episodes["dataset_from_index"], e.meta.episodes["dataset_to_index"], episode_indices_to_use=e.train_episodes,
            shuffle=True, seed=seed + i, absolute_to_relative_idx=train_ds.absolute_to_relative_idx,
        )  # fmt: skip
        collate = lerobot_collate_fn if e.meta.has_language_columns else None
        loader = torch.utils.data.DataLoader(train_ds, batch_size=batch_size, sampler=sampler, collate_fn=collate,
                                             generator=torch.Generator().manual_seed(seed + i))  # fmt: skip
        e.batches = _batches(loader)
        if e.val_episodes:
            val_ds = chunks(e.val_episodes, False)
            e.val_frames = len(val_ds)
            e.val_loader = torch.utils.data.DataLoader(val_ds, batch_size=batch_size, collate_fn=collate)
    cache_s = time.perf_counter() - t0
    weights = np.array([e.train_frames for e in embodiments], dtype=float)
    order = rng(seed, "pretrain", "embodiments").choice(len(embodiments), size=steps, p=weights / weights.sum())
    drawn = np.zeros(len(embodiments), dtype=int)

    def batch_fn(step: int) -> dict[str, Any]:
        e = embodiments[int(order[step])]
        drawn[int(order[step])] += 1
        return e.prepare(next(e.batches), width)

    val_by_embodiment: dict[str, float] = {}  # the latest validation, per embodiment

    def record(at: int, train_loss: float) -> dict[str, Any]:
        held_out = [e for e in embodiments if e.val_loader is not None]
        val_by_embodiment.update({e.name: _validate(policy, lambda b, e=e: e.prepare(b, width), e.val_loader, seed, val_max_batches)
                                  for e in held_out})  # fmt: skip
        val = frame_weighted({e.name: (val_by_embodiment[e.name], e.val_frames) for e in held_out})
        return {"step": at, "train_loss": train_loss, "val_loss": val, "lr": optimizer.param_groups[0]["lr"]}

    policy.train()
    loop = run_loop(
        parameters=policy.parameters(), optimizer=optimizer, scheduler=scheduler, steps=steps, batch_fn=batch_fn,
        loss_fn=lambda b: policy.forward(b)[0], record=record, record_every=log_every or max(1, steps // 50),
        grad_clip_norm=optim_cfg.grad_clip_norm, batch_size=lambda b: len(b["index"]), desc="pretrain base", progress=progress,
    )  # fmt: skip
    final = out / PRETRAINED_MODEL_DIR
    policy.save_pretrained(final)
    primary.pre.save_pretrained(final)
    primary.post.save_pretrained(final)
    write_curve(out / CURVE_FILE, loop.curve, CURVE_COLUMNS)
    per = [{"root": str(e.root), "repo_id": e.repo_id, "offset": e.offset, "dims": e.dims, "cameras": e.cameras,
            "episodes": e.meta.total_episodes, "train_frames": e.train_frames, "val_episodes": e.val_episodes, "val_frames": e.val_frames,
            "batches_drawn": int(d), "processors_saved": e is primary} for e, d in zip(embodiments, drawn)]  # fmt: skip
    write_json(final / EMBODIMENTS_FILE, {"layout_width": width, "layout_names": cfg.action_feature_names, "embodiments": per})
    last = loop.curve[-1] if loop.curve else {}
    summary = {
        "policy_type": cfg.type, "steps": loop.steps, "batch_size": batch_size, "seed": seed, "layout_width": width,
        "train_loss": last.get("train_loss", math.nan), "val_loss": last.get("val_loss"),
        "val_loss_by_embodiment": {k: round(v, 4) for k, v in val_by_embodiment.items()}, "samples_per_s": loop.samples_per_s,
        "compute_samples_per_s": loop.compute_samples_per_s, "cache_seconds": cache_s, "torch_threads": torch.get_num_threads(),
        "n_parameters": sum(p.numel() for p in policy.parameters()), "embodiments": per,
    }  # fmt: skip
    write_json(out / SUMMARY_FILE, summary)
    return summary


def frame_weighted(losses: dict[str, tuple[float, int]]) -> float | None:
    """The mean of {name: (loss, held-out frames)} weighted by frames; None when nothing is held out."""
    frames = sum(n for _, n in losses.values())
    if not losses or frames <= 0:
        return None
    return float(sum(loss * n for loss, n in losses.values()) / frames)


def base_layout(base: str | Path, mode: str = "handheld") -> dict[str, int]:
    """The DexVLAConfig fields (`padded_dim`, `embodiment_offset`) that put a `mode` (handheld / arm)
    policy in the base's layout, read from its embodiments.json."""
    file = Path(base) / EMBODIMENTS_FILE
    if not file.is_file():
        raise ConfigError(f"{file}: no embodiments file; is {base} a base model written by pipeline.policies.pretrain?")
    width = int(json.loads(file.read_text())["layout_width"])
    return {"padded_dim": width, "embodiment_offset": ARM_SLOTS if mode == "handheld" else 0}

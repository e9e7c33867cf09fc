"""Training one DexGrasp-VLA variant as the `hand_vla` stage does (stages/hand_vla.py), for the stage and
for studies that change one setting of it (benchmarks/dropout.py)."""

from __future__ import annotations

from pathlib import Path

import torch

from pipeline import paths
from pipeline.config import Params
from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.pretrain import base_layout
from pipeline.policies.train import TrainResult, train
from pipeline.seeding import derive_seed


def hand_vla_config(
    params: Params, variant: str, dropout: float | None = None, base: str | Path = paths.BASE_MODEL_PRETRAINED,
) -> tuple[DexVLAConfig, str, bool, dict]:  # fmt: skip
    """(policy config, init, SFT path, layout) of `variant` from params' `hand_vla` section; `dropout`
    replaces the section's `dropout`, `base` the base model a from-base variant starts from, for a study."""
    cfg = params.hand_vla
    if variant not in cfg.variants:
        raise ConfigError(f"hand_vla: variant {variant!r} is not in params hand_vla.variants {list(cfg.variants)}")
    tactile, init, sft = cfg.variant(variant)
    layout = base_layout(base) if init == "base" else {}
    policy = DexVLAConfig(
        cameras=None, tactile=tactile,  # None: the dataset's cameras, its one wrist camera
        optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps, freeze_vision=sft, train_autocast="auto" if sft else "off",
        device="cpu", dropout=cfg.dropout if dropout is None else dropout, **layout,
    )  # fmt: skip
    return policy, init, sft, layout


def train_hand_vla(
    params: Params, variant: str, out: str | Path, *, dropout: float | None = None, steps: int | None = None,
    val_max_batches: int | None = None, log_every: int | None = None, keep: str = "best_val", progress: bool = True,
    base: str | Path = paths.BASE_MODEL_PRETRAINED,
) -> tuple[TrainResult, str, bool, dict]:  # fmt: skip
    """Train `variant` on data/hand_vla_features into `out` with the stage's data, seed and selection rule
    (`steps`, `log_every`, `val_max_batches`, `keep` default to the stage's; `base`: the base model a
    from-base variant starts from). Returns (result, init, SFT path, layout)."""
    cfg = params.hand_vla
    policy, init, sft, layout = hand_vla_config(params, variant, dropout, base)
    torch.set_num_threads(cfg.torch_threads)
    result = train(
        policy, paths.HAND_VLA_FEATURES.root, out, steps=cfg.steps if steps is None else steps, batch_size=cfg.batch_size,
        seed=derive_seed(params.seed, "hand_vla"), val_episodes=cfg.val_episodes, log_every=cfg.eval_every if log_every is None else log_every,
        val_max_batches=val_max_batches, keep=keep, tactile_encoder=paths.TACTILE_AE_MODEL, repo_id=paths.HAND_VLA_FEATURES.repo_id,
        init_from=base if init == "base" else None, progress=progress,
    )  # fmt: skip
    return result, init, sft, layout

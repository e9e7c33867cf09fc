"""Pretraining the base model as the `base_model` stage does (stages/base_model.py), for the stage and for
studies that change one setting of it (benchmarks/base_dropout.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from pipeline import paths
from pipeline.config import Params
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.pretrain import pretrain
from pipeline.seeding import derive_seed


def base_model_config(params: Params, dropout: float | None = None) -> DexVLAConfig:
    """The base's DexVLA config from params' `base_model` section: every camera, no tactile, DexVLA's
    sizes; `dropout` replaces DexVLA's default (0.05) for a study."""
    cfg = params.base_model
    extra = {} if dropout is None else {"dropout": dropout}
    return DexVLAConfig(cameras=None, tactile="none", optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps,
                        train_autocast=cfg.train_autocast, device="cpu", **extra)  # fmt: skip


def train_base_model(
    params: Params, out: str | Path, *, dropout: float | None = None, steps: int | None = None,
    log_every: int | None = None, val_max_batches: int | None = 4, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Pretrain the base on every base_data embodiment into `out` with the stage's data, seed and schedule
    (`steps`, `log_every` default to the stage's; a shorter run keeps the stage's learning-rate decay).
    Returns pretrain's summary."""
    cfg = params.base_model
    torch.set_num_threads(cfg.torch_threads)
    return pretrain(
        base_model_config(params, dropout), paths.base_data_datasets(params.base_data), out,
        steps=cfg.steps if steps is None else steps, batch_size=cfg.batch_size, seed=derive_seed(params.seed, "base_model"),
        val_fraction=cfg.val_fraction, log_every=cfg.eval_every if log_every is None else log_every,
        val_max_batches=val_max_batches, progress=progress,
    )  # fmt: skip

"""The one training-loop skeleton the tactile autoencoder, the LSTM and the VLA trainers share.

Each trainer supplies a batch function (data, timed apart) and a loss function (compute); the loop
does the optimiser step, gradient clipping, the learning-rate schedule, torch's thread count, the
progress bar, the training curve and the timings, in the same order for every model:
loss -> zero_grad -> backward -> clip -> optimiser step -> scheduler step.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

Row = dict[str, float | int | None]


def warmup_cosine(step: int, total_steps: int, warmup_steps: int, final_fraction: float) -> float:
    """Learning-rate factor: linear warmup over warmup_steps, then cosine decay to final_fraction at total_steps."""
    if step < warmup_steps:
        return (step + 1) / warmup_steps
    progress = min(1.0, (step - warmup_steps) / max(1, total_steps - warmup_steps))
    return float(final_fraction + (1 - final_fraction) * 0.5 * (1 + np.cos(np.pi * progress)))


def adamw_warmup_cosine(
    params: Iterable[torch.nn.Parameter], lr: float, weight_decay: float, total_steps: int, warmup_steps: int,
    final_fraction: float,
) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:  # fmt: skip
    """AdamW with linear warmup then cosine decay to lr * final_fraction: the hand-copilot trainers' optimiser."""
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: warmup_cosine(s, total_steps, warmup_steps, final_fraction))
    return opt, sched


@dataclass
class LoopResult:
    """What the loop measured: the curve rows, the steps run and where the time went."""

    curve: list[Row]
    steps: int
    samples: int = 0
    data_seconds: float = 0.0  # inside batch_fn
    compute_seconds: float = 0.0  # loss, backward and optimiser step
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        return self.data_seconds + self.compute_seconds

    @property
    def samples_per_s(self) -> float:
        """Wall clock, data included."""
        return self.samples / self.seconds if self.seconds else 0.0

    @property
    def compute_samples_per_s(self) -> float:
        return self.samples / self.compute_seconds if self.compute_seconds else 0.0


def run_loop(
    *,
    parameters: Iterable[torch.nn.Parameter],
    optimizer: torch.optim.Optimizer,
    scheduler: Any,
    steps: int,
    batch_fn: Callable[[int], Any],
    loss_fn: Callable[[Any], torch.Tensor],
    record: Callable[[int, float], Row],
    record_every: int,
    grad_clip_norm: float = 0.0,
    torch_threads: int | None = None,
    start_step: int = 0,
    curve: list[Row] | None = None,
    batch_size: Callable[[Any], int] = len,
    after_step: Callable[[int], None] | None = None,
    desc: str = "train",
    progress: bool = True,
) -> LoopResult:
    """Run optimiser steps `start_step + 1 .. steps`.

    batch_fn(i): the batch of 0-based step i (timed as data). loss_fn(batch): the scalar loss (timed as
    compute, with the backward and optimiser step). Every `record_every` steps and at the last one,
    `record(step, mean train loss since the last row)` makes a curve row (validation goes there).
    after_step(step) runs after each step (checkpoints). torch_threads: intra-op threads while
    training, restored afterwards (two threads on a 2-core machine ran the small models ~40x slower).
    """
    params = list(parameters)
    rows: list[Row] = curve if curve is not None else []  # appended to in place: checkpoints see it grow
    result = LoopResult(rows, start_step)
    previous_threads = torch.get_num_threads()
    if torch_threads is not None:
        torch.set_num_threads(torch_threads)
    running, seen = 0.0, 0
    bar = tqdm(total=steps, initial=start_step, desc=desc, disable=not progress, dynamic_ncols=True)
    try:
        for i in range(start_step, steps):
            t0 = time.perf_counter()
            batch = batch_fn(i)
            t1 = time.perf_counter()
            loss = loss_fn(batch)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if grad_clip_norm:
                torch.nn.utils.clip_grad_norm_(params, grad_clip_norm)
            optimizer.step()
            if scheduler is not None:
                scheduler.step()
            value = loss.item()
            result.compute_seconds += time.perf_counter() - t1
            result.data_seconds += t1 - t0
            result.samples += batch_size(batch)
            running, seen = running + value, seen + 1
            step = i + 1
            result.steps = step
            bar.update(1)
            if step % record_every == 0 or step == steps:
                rows.append(record(step, running / seen))
                running, seen = 0.0, 0
                bar.set_postfix({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in rows[-1].items() if k.endswith("loss")})
            if after_step is not None:
                after_step(step)
    finally:
        bar.close()
        torch.set_num_threads(previous_threads)
    return result

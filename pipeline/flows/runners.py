"""The Prefect task runner for params.yaml `parallel`: the flows' tasks run where the stages' do.

- `local`, one worker: Prefect's thread-pool runner with one thread, in the flow's process.
- `local`, more: Prefect's process pool of spawned workers, set up as `pipeline.parallel`'s are (they
  die with the flow, one intra-op thread each).
- `dask`: prefect-dask's `DaskTaskRunner` on the cluster `pipeline.parallel.dask` starts or joins (a
  LocalCluster here, or `parallel.address`), whose workers carry the same worker plugin. One cluster
  per process, shared by the stages' pool and the flows.
Every task is a function of its inputs alone, so results do not depend on the runner or the worker
count (tests/flows/test_evaluate_flow.py).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

from pipeline.config import ParallelConfig
from pipeline.parallel import _init_worker, _threads, worker_count

R = TypeVar("R")


def task_runner(cfg: ParallelConfig, workers: int, threads: int = 1) -> Any:
    """A Prefect task runner for `cfg` with `workers` workers (0: one per core)."""
    if cfg.backend == "dask":
        from prefect_dask import DaskTaskRunner

        from pipeline.parallel.dask import dask_client

        return DaskTaskRunner(address=dask_client(cfg, workers, threads).scheduler.address)
    from prefect.task_runners import ProcessPoolTaskRunner, ThreadPoolTaskRunner

    n = worker_count(workers)
    if n <= 1:
        return ThreadPoolTaskRunner(max_workers=1)
    return ProcessPoolTaskRunner(max_workers=n, initializer=_init_worker, initargs=(os.getpid(), threads))


def in_worker(fn: Callable[..., R], *args: Any, threads: int = 1) -> R:
    """Call `fn(*args)` with `threads` intra-op threads, as a pool worker would (in the flow's own
    process too, so that results do not depend on where the task ran)."""
    with _threads(threads):
        return fn(*args)

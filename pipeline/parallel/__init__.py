"""The one pool every parallel stage uses: collection, grasp checks, evaluation, publishing.

`imap(fn, items, workers)` yields `(index, fn(items[index]))` as each finishes; `map_ordered`
returns the results in input order. Both show a progress bar with an ETA. Two backends, chosen by
params.yaml `parallel` (`configure`, which every stage calls with its params):
- `local` (the default): `workers <= 1` runs in this process (no start-up cost, same results);
  more runs spawned worker processes on this machine.
- `dask`: a Dask cluster, `distributed.LocalCluster` here or an existing one at `parallel.address`
  (docs/scale_out.md). A task whose worker dies is run again elsewhere: every task is a function of
  its item alone (an episode of its seed), so results are the same whichever backend and worker count.
Worker processes:
- die with their parent (the stage): PR_SET_PDEATHSIG (from their first import of pipeline, see
  pipeline/__init__) plus a watchdog thread in local workers, a
  watchdog on the stage's pid in LocalCluster workers, so a `kill -9` of the stage leaves none;
- use `threads` intra-op threads each (one per core: more only contend), in-process runs too, so
  results do not depend on the worker count;
- are stopped at once when the caller stops (an error, Ctrl-C): finished results were already yielded.
`fn` must be picklable (a module-level function or a partial of one); it and what it loads (a model,
the catalog) stay cached in each worker process across tasks.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context
from typing import TypeVar

from tqdm import tqdm

from pipeline import STAGE_PID_VAR, die_with_parent
from pipeline.config import ParallelConfig

T = TypeVar("T")
R = TypeVar("R")

WATCHDOG_S = 0.5
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


_BACKEND = ParallelConfig()


def configure(cfg: ParallelConfig) -> None:
    """Use `cfg`'s backend for every `imap` / `map_ordered` of this process (stages call it with params)."""
    global _BACKEND
    _BACKEND = cfg


@contextmanager
def backend(cfg: ParallelConfig) -> Iterator[None]:
    """Use `cfg`'s backend inside the block (tests, benchmarks)."""
    previous = _BACKEND
    configure(cfg)
    try:
        yield
    finally:
        configure(previous)


def worker_count(requested: int) -> int:
    """`requested` workers, or one per core available to this process when 0."""
    return requested if requested > 0 else max(1, len(os.sched_getaffinity(0)))


def imap(
    fn: Callable[[T], R], items: Sequence[T], workers: int, *, desc: str, unit: str = "item",
    total: int | None = None, initial: int = 0, threads: int = 1, progress: bool = True,
) -> Iterator[tuple[int, R]]:  # fmt: skip
    """Yield (i, fn(items[i])) for every item as it finishes (completion order).

    total / initial: the progress bar's size and starting count (a resumed run shows what was done).
    """
    bar = tqdm(total=len(items) + initial if total is None else total, initial=initial, desc=desc, unit=unit,
               disable=not progress, dynamic_ncols=True)  # fmt: skip
    try:
        if _BACKEND.backend == "dask":
            from pipeline.parallel.dask import dask_imap

            yield from dask_imap(_BACKEND, fn, items, workers, threads, bar)
            return
        if workers <= 1 or len(items) <= 1:
            with _threads(threads):
                for i, item in enumerate(items):
                    result = fn(item)
                    bar.update(1)
                    yield i, result
            return
        pool = _local_pool(workers, threads)
        pending: dict[Future, int] = {}
        try:
            pending = {pool.submit(fn, item): i for i, item in enumerate(items)}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=pending.__getitem__):
                    i = pending.pop(fut)
                    result = fut.result()
                    bar.update(1)
                    yield i, result
        except BaseException:
            _stop(pool)  # an error, Ctrl-C, the caller stopped early: end the workers now
            raise
        finally:
            if pending:  # the caller stopped consuming (e.g. a generator closed early)
                _stop(pool)
    finally:
        bar.close()


def map_ordered(
    fn: Callable[[T], R], items: Sequence[T], workers: int, *, desc: str, unit: str = "item", threads: int = 1,
    progress: bool = True,
) -> list[R]:  # fmt: skip
    """[fn(item) for item in items], computed in parallel, in input order."""
    out: list[R | None] = [None] * len(items)
    for i, result in imap(fn, items, workers, desc=desc, unit=unit, threads=threads, progress=progress):
        out[i] = result
    return out  # type: ignore[return-value]


_POOLS: dict[tuple[int, int], ProcessPoolExecutor] = {}


def _local_pool(workers: int, threads: int) -> ProcessPoolExecutor:
    """The process's pool of `workers` spawned workers, started once and kept for the next call (its
    workers keep what they loaded: the catalog, a model), shut down at exit."""
    key = (workers, threads)
    if key not in _POOLS:
        import atexit

        os.environ[STAGE_PID_VAR] = str(os.getpid())  # the workers die with this process from their first import of pipeline
        pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=get_context("spawn"), initializer=_init_worker, initargs=(os.getpid(), threads),
        )  # fmt: skip
        _POOLS[key] = pool
        atexit.register(_stop, pool)
    return _POOLS[key]


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (their finished work was already yielded)."""
    for key, p in list(_POOLS.items()):
        if p is pool:
            del _POOLS[key]
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


@contextmanager
def _threads(n: int) -> Iterator[None]:
    """Run a block with `n` intra-op threads (as a worker would), restoring the previous count."""
    torch = sys.modules.get("torch")
    previous = torch.get_num_threads() if torch is not None else None
    saved = {k: os.environ.get(k) for k in THREAD_VARS}
    os.environ.update({k: str(n) for k in THREAD_VARS})
    if torch is not None:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        torch = sys.modules.get("torch")
        if torch is not None and previous is not None:
            torch.set_num_threads(previous)


def _init_worker(parent_pid: int, threads: int) -> None:
    """In each worker: die with the parent, and use `threads` intra-op threads."""
    die_with_parent()  # not Linux: the watchdog below still ends the worker
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watchdog() -> None:
        while True:
            threading.Event().wait(WATCHDOG_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watchdog, name="parent-watchdog", daemon=True).start()
    os.environ.update({k: str(threads) for k in THREAD_VARS})
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)

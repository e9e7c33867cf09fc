"""The Dask backend of pipeline/parallel: a LocalCluster on this machine or an existing cluster.

Imported only when params.yaml `parallel.backend` is `dask` (distributed takes a second to import).
"""

from __future__ import annotations

import atexit
import logging
import os
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from distributed import Client, LocalCluster, WorkerPlugin, as_completed

from pipeline import STAGE_PID_VAR
from pipeline.config import ParallelConfig
from pipeline.parallel import THREAD_VARS, WATCHDOG_S, worker_count

T = TypeVar("T")
R = TypeVar("R")
_CLIENTS: dict[tuple, Client] = {}
logging.getLogger("distributed").setLevel(logging.WARNING)  # the scheduler's INFO lines would bury the progress bar


def dask_imap(cfg: ParallelConfig, fn: Callable[[T], R], items: Sequence[T], workers: int, threads: int, bar: Any) -> Iterator[tuple[int, R]]:
    """Yield (i, fn(items[i])) as the cluster finishes them, updating `bar`."""
    client = dask_client(cfg, workers, threads)
    futures = client.map(fn, list(items), pure=False)  # pure=False: every call runs, keys never collide
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for fut, result in as_completed(futures, with_results=True):
            bar.update(1)
            yield index[fut.key], result
    finally:
        client.cancel([f for f in futures if not f.done()])


def dask_client(cfg: ParallelConfig, workers: int, threads: int = 1) -> Any:
    """The process's Dask client for `cfg`: a LocalCluster of `workers` single-threaded worker processes
    (started once per process, closed at exit), or a client of the cluster at `cfg.address`."""
    key = (cfg.address, worker_count(workers) if not cfg.address else 0, threads)
    if key not in _CLIENTS:
        if cfg.address:
            client = Client(cfg.address)
            client.register_plugin(_WorkerSetup(threads, None))
        else:
            os.environ[STAGE_PID_VAR] = str(os.getpid())  # its workers die with this process (pipeline/__init__)
            cluster = LocalCluster(n_workers=key[1], threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=40)  # fmt: skip  (40: logging.ERROR)
            client = Client(cluster)
            client.register_plugin(_WorkerSetup(threads, os.getpid()))
            atexit.register(_close, client, cluster)
        _CLIENTS[key] = client
    return _CLIENTS[key]


def _close(client: Any, cluster: Any) -> None:
    client.close()
    cluster.close()


class _WorkerSetup(WorkerPlugin):
    """A Dask worker plugin: `threads` intra-op threads and, on a LocalCluster, death with the stage."""

    name = "dexcopilot-worker-setup"

    def __init__(self, threads: int, stage_pid: int | None) -> None:
        self.threads, self.stage_pid = threads, stage_pid

    def setup(self, worker: Any) -> None:
        os.environ.update({k: str(self.threads) for k in THREAD_VARS})
        if "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(self.threads)
        if self.stage_pid is not None:
            pid = self.stage_pid

            def watchdog() -> None:
                while True:
                    threading.Event().wait(WATCHDOG_S)
                    try:
                        os.kill(pid, 0)
                    except ProcessLookupError:
                        os._exit(1)

            threading.Thread(target=watchdog, name="stage-watchdog", daemon=True).start()

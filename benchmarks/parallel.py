"""Scale-out benchmark -> reports/bench/parallel.json.

1. Episodes per minute of the hand-demo collection (the first `bench.parallel_episodes` episodes of
   the hand_demos plan) with 1 worker (in this process) and 2 local workers, and with a 2-worker
   Dask LocalCluster, each after a warm-up (workers started, modules imported: what a long
   collection pays once); the 2-vs-1 ratio is measured in this one run. The goal is >= 1.8x on 2 cores.
2. Per-task overhead: `bench.parallel_tasks` trivial tasks through the local pool and through Dask,
   per task, beside the time to start the LocalCluster.
"""

from __future__ import annotations

import time
from functools import partial

import pipeline  # noqa: F401, I001  (sets MUJOCO_GL before mujoco is first imported)
from benchmarks.probe import machine_info, machine_probe_us
from pipeline.artifacts import wall_time_s, write_report
from pipeline.config import ParallelConfig
from pipeline.errors import exit_on_error
from pipeline.parallel import backend, map_ordered
from pipeline.parallel.dask import dask_client
from pipeline.params import load_params
from pipeline.paths import BENCH_PARALLEL, CATALOG
from pipeline.rollout.hand_demo import hand_demo_episode, plan_hand_demos
from pipeline.sim.objects import load_catalog

LOCAL, DASK = ParallelConfig(), ParallelConfig(backend="dask")


def _noop(x: int) -> int:
    return x


def _rate(cfg: ParallelConfig, workers: int, specs: list, sim) -> dict:
    worker = partial(hand_demo_episode, sim, CATALOG)
    with backend(cfg):
        map_ordered(worker, specs[: 2 * workers], workers, desc="warm-up", progress=False)  # workers up, imports done
        t0 = time.perf_counter()
        map_ordered(worker, specs, workers, desc=f"{cfg.backend} x{workers}", unit="episode")
        seconds = time.perf_counter() - t0
    return {"episodes": len(specs), "seconds": round(seconds, 2), "episodes_per_min": round(60 * len(specs) / seconds, 2)}


HEADLINE = ("collection.speedup_2_vs_1", "collection.dask_speedup_2_vs_1")


def _overhead(cfg: ParallelConfig, n: int) -> float:
    with backend(cfg):
        map_ordered(_noop, list(range(4)), 2, desc="warm-up", progress=False)  # workers up, imports done
        t0 = time.perf_counter()
        map_ordered(_noop, list(range(n)), 2, desc="no-op", progress=False)
        return round(1000 * (time.perf_counter() - t0) / n, 3)


def main() -> None:
    params = load_params()
    n_episodes, n_tasks = params.bench.parallel_episodes, params.bench.parallel_tasks
    specs = plan_hand_demos(params.hand_demos, load_catalog(CATALOG), params.seed)[:n_episodes]
    probe = machine_probe_us()
    t0 = time.perf_counter()
    dask_client(DASK, 2)
    cluster_start_s = round(time.perf_counter() - t0, 2)
    one, two = _rate(LOCAL, 1, specs, params.sim), _rate(LOCAL, 2, specs, params.sim)
    dask = _rate(DASK, 2, specs, params.sim)
    report = {
        "collection": {
            "local_1_worker": one, "local_2_workers": two, "dask_local_cluster_2_workers": dask,
            "speedup_2_vs_1": round(two["episodes_per_min"] / one["episodes_per_min"], 3),
            "dask_speedup_2_vs_1": round(dask["episodes_per_min"] / one["episodes_per_min"], 3),
            "target_speedup": 1.8,
        },
        "per_task_overhead_ms": {"local_pool": _overhead(LOCAL, n_tasks), "dask_local_cluster": _overhead(DASK, n_tasks),
                                 "tasks": n_tasks},  # fmt: skip
        "dask_local_cluster_start_s": cluster_start_s,
        "notes": "hand_demos episodes (handheld grasps, tactile on, no rendering); 1 worker runs in the stage's "
        "process, 2 local workers are spawned processes, Dask is a LocalCluster of 2 single-threaded workers; "
        "overhead = wall time per no-op task on 2 workers after a warm-up",
        "machine": machine_info(probe),
    }
    report["wall_time_s"] = wall_time_s()
    write_report(report, BENCH_PARALLEL.report, BENCH_PARALLEL.metrics, HEADLINE)
    print(report["collection"], report["per_task_overhead_ms"])


if __name__ == "__main__":
    exit_on_error(main)

"""Scale-out benchmark -> reports/bench/parallel.json.

1. Episodes per minute of the hand-demo collection (the first `bench.parallel_episodes` episodes of
   the hand_demos plan) with 1 worker (in this process) and 2 local workers, and with a 2-worker
   Dask LocalCluster, each after a warm-up (workers started, modules imported: what a long
   collection pays once). The three runs alternate over `bench.parallel_rounds` rounds, each round in
   another order, so a change of the machine's speed hits them alike; the 2-vs-1 ratio is taken
   within each round, and the report gives the median of the rounds' ratios. The goal is >= 1.8x on 2 cores.
2. Per-task overhead: `bench.parallel_tasks` trivial tasks through the local pool and through Dask,
   per task, beside the time to start the LocalCluster.
"""

from __future__ import annotations

import statistics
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


RUNS = {"local_1_worker": (LOCAL, 1), "local_2_workers": (LOCAL, 2), "dask_local_cluster_2_workers": (DASK, 2)}


def _seconds(cfg: ParallelConfig, workers: int, specs: list, sim, *, warm_up: bool = False) -> float:
    worker = partial(hand_demo_episode, sim, CATALOG)
    with backend(cfg):
        if warm_up:  # workers up, imports done
            map_ordered(worker, specs[: 2 * workers], workers, desc="warm-up", progress=False)
            return 0.0
        t0 = time.perf_counter()
        map_ordered(worker, specs, workers, desc=f"{cfg.backend} x{workers}", unit="episode")
        return time.perf_counter() - t0


def collection_rates(specs: list, sim, rounds: int) -> dict:
    """Each run of RUNS, warmed up once, then timed `rounds` times in alternation (round r starts at run r mod 3)."""
    for cfg, workers in RUNS.values():
        _seconds(cfg, workers, specs, sim, warm_up=True)
    names = list(RUNS)
    seconds: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names):] + names[: r % len(names)]:
            seconds[name].append(_seconds(*RUNS[name], specs, sim))
    out: dict = {}
    for name, got in seconds.items():
        median = statistics.median(got)
        out[name] = {"episodes": len(specs), "seconds": round(median, 2), "episodes_per_min": round(60 * len(specs) / median, 2),
                     "seconds_by_round": [round(x, 2) for x in got]}  # fmt: skip
    for key, name in (("speedup_2_vs_1", "local_2_workers"), ("dask_speedup_2_vs_1", "dask_local_cluster_2_workers")):
        by_round = [one / two for one, two in zip(seconds["local_1_worker"], seconds[name], strict=True)]
        out[key] = round(statistics.median(by_round), 3)
        out[f"{key}_by_round"] = [round(x, 3) for x in by_round]
    out["rounds"], out["target_speedup"] = rounds, 1.8
    return out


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
    report = {
        "collection": collection_rates(specs, params.sim, params.bench.parallel_rounds),
        "per_task_overhead_ms": {"local_pool": _overhead(LOCAL, n_tasks), "dask_local_cluster": _overhead(DASK, n_tasks),
                                 "tasks": n_tasks},  # fmt: skip
        "dask_local_cluster_start_s": cluster_start_s,
        "notes": "hand_demos episodes (handheld grasps, tactile on, no rendering); 1 worker runs in the stage's "
        "process, 2 local workers are spawned processes, Dask is a LocalCluster of 2 single-threaded workers; "
        "overhead = wall time per no-op task on 2 workers after a warm-up; "
        "speedups: the median over rounds of the ratio within one round",
        "machine": machine_info(probe),
    }
    report["wall_time_s"] = wall_time_s()
    write_report(report, BENCH_PARALLEL.report, BENCH_PARALLEL.metrics, HEADLINE)
    print(report["collection"], report["per_task_overhead_ms"])


if __name__ == "__main__":
    exit_on_error(main)

"""Prefect's own cost per task -> reports/bench/prefect.json (not a DVC stage: it starts Prefect's
ephemeral server, a minute on this machine kind, which the DAG should not pay).

    python -m benchmarks.prefect_tasks [--tasks 200]

The same no-op task submitted `--tasks` times from one flow on each task runner the flows use
(`pipeline.flows.runners.task_runner`: one thread; a 2-worker process pool; a 2-worker Dask
LocalCluster), after a warm-up round in the same flow, beside `pipeline.parallel`'s pool and Dask
without Prefect, in this one run: the difference is what Prefect's task engine (state tracking, the
API calls to its server) adds to each task. Also the ephemeral server's start and an empty flow run.
Prefect runs with a private PREFECT_HOME, analytics off, unless PREFECT_API_URL points at a server.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

if not os.environ.get("PREFECT_API_URL"):  # a private ephemeral server, as the flow tests use
    os.environ.setdefault("PREFECT_HOME", tempfile.mkdtemp(prefix="dexcopilot-prefect-bench-"))
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "600")
os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
os.environ.setdefault("DO_NOT_TRACK", "1")
os.environ.setdefault("PREFECT_LOGGING_LEVEL", "WARNING")

import pipeline  # noqa: F401, E402, I001  (sets MUJOCO_GL before mujoco is first imported)
from benchmarks.parallel import DASK, LOCAL, _noop, _overhead  # noqa: E402
from benchmarks.probe import machine_info, machine_probe_us  # noqa: E402
from pipeline.artifacts import wall_time_s, write_json  # noqa: E402
from pipeline.config import ParallelConfig  # noqa: E402
from pipeline.errors import ConfigError, exit_on_error  # noqa: E402
from pipeline.paths import bench_reports  # noqa: E402

REPORT = bench_reports("prefect").report  # a committed report, not a DVC metric (this is no stage)
RUNNERS = {"thread_1_worker": (LOCAL, 1), "process_pool_2_workers": (LOCAL, 2), "dask_2_workers": (DASK, 2)}
WARM_UP = 4


def _per_task_ms(cfg: ParallelConfig, workers: int, n: int) -> float:
    """Wall ms per no-op task of one flow run on the runner for (cfg, workers), warm-up excluded."""
    from prefect import flow, task

    from pipeline.flows.runners import task_runner

    noop = task(_noop, name="noop")

    @flow(name="bench-prefect-tasks", task_runner=task_runner(cfg, workers), log_prints=False)
    def tasks(count: int) -> float:
        [f.result() for f in noop.map(list(range(WARM_UP)))]  # workers up, task engine warm
        t0 = time.perf_counter()
        results = [f.result() for f in noop.map(list(range(count)))]
        if results != list(range(count)):
            raise RuntimeError("the no-op tasks returned other values than they were given")
        return time.perf_counter() - t0

    return round(1000 * tasks(n) / n, 3)


def _empty_flow_s() -> tuple[float, float]:
    """Seconds of the first flow run (the ephemeral server starts) and of a second one."""
    from prefect import flow

    @flow(name="bench-prefect-empty")
    def empty() -> None:
        return None

    out = []
    for _ in range(2):
        t0 = time.perf_counter()
        empty()
        out.append(round(time.perf_counter() - t0, 2))
    return out[0], out[1]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=200, help="no-op tasks per runner (default 200)")
    args = ap.parse_args(argv)
    if args.tasks < 1:
        raise ConfigError(f"--tasks must be >= 1, got {args.tasks}")
    probe = machine_probe_us()
    first_s, second_s = _empty_flow_s()
    print(f"flow runs: first {first_s} s (server start), second {second_s} s", flush=True)
    prefect = {}
    for name, (cfg, w) in RUNNERS.items():
        prefect[name] = _per_task_ms(cfg, w, args.tasks)
        print(f"{name}: {prefect[name]} ms per task", flush=True)
    without = {"local_pool_2_workers": _overhead(LOCAL, args.tasks), "dask_2_workers": _overhead(DASK, args.tasks)}
    report = {
        "per_task_ms": prefect,
        "without_prefect_ms": without,
        "prefect_adds_ms": {"process_pool_vs_local_pool": round(prefect["process_pool_2_workers"] - without["local_pool_2_workers"], 3),
                            "dask": round(prefect["dask_2_workers"] - without["dask_2_workers"], 3)},  # fmt: skip
        "tasks": args.tasks,
        "flow_run_s": {"first (ephemeral server starts)": first_s, "second": second_s},
        "server": os.environ.get("PREFECT_API_URL") or "ephemeral (private PREFECT_HOME)",
        "notes": "wall time per no-op task after a warm-up round in the same flow; Prefect tasks are submitted with "
        "task.map and their results gathered in order; 'without Prefect' is pipeline.parallel's map_ordered on "
        "the same backends (as benchmarks/parallel.py). A closed-loop trial takes seconds, so both are small beside it.",
        "machine": machine_info(probe),
    }
    report["wall_time_s"] = wall_time_s()
    write_json(REPORT, report)
    print(report["per_task_ms"], report["without_prefect_ms"], report["flow_run_s"])


if __name__ == "__main__":
    exit_on_error(main)

"""Simulation speed benchmark -> reports/bench/sim.json (one process pinned to one core).

Measures control ticks per second (30 Hz ticks of 16 physics substeps each) while the hand holds a
lifted catalog object (the scripted grasp of pipeline/sim/grasp_check.py), in `arm` mode (UR3e
driven through QP IK) and in `handheld` mode, each with tactile off, tactile on, and tactile on
with three cameras at the default image size.
Reports medians over repeats, the tactile overhead ratio, and the real-time factor.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from datetime import datetime, timezone
from importlib.metadata import version
from pathlib import Path

import pipeline  # noqa: F401, I001  (sets MUJOCO_GL before mujoco is first imported)
from benchmarks.probe import machine_probe_us
from pipeline.artifacts import wall_time_s, write_report
from pipeline.config import GraspCheckConfig, replace
from pipeline.errors import exit_on_error
from pipeline.params import load_params
from pipeline.paths import BENCH_SIM, CATALOG, GRASP_CHECK
from pipeline.rollout.grasp_check import scripted_grasp
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import load_catalog

GRASP_REPORT = Path(GRASP_CHECK.report)  # the bench holds objects this check held
HEADLINE = tuple(f"results.{m}_holding.ticks_per_s_tactile_on" for m in ("arm", "handheld"))


def _holding_env(sim, catalog, name: str, mode: str) -> tuple[DexEnv, dict]:
    """An env whose hand has grasped and lifted `name` with the scripted grasp (arm: through IK)."""
    env = DexEnv(sim, catalog, EnvOptions(mode=mode, max_time_s=1e9))
    result = scripted_grasp(env, name, GraspCheckConfig(hold_s=0.5), seed=0)
    return env, {"hand": env._hand_target.copy(), "held": result.held}


def _held_by_arm(sim, catalog, name: str) -> bool:
    env, action = _holding_env(sim, catalog, name, "arm")
    env.close()
    return bool(action["held"])


def _ticks_per_s(env: DexEnv, action: dict, ticks: int) -> float:
    t0 = time.perf_counter()
    for _ in range(ticks):
        env.step(action)
    return ticks / (time.perf_counter() - t0)


def main() -> None:
    params = load_params(sys.argv[1] if len(sys.argv) > 1 else "params.yaml")
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    catalog = load_catalog(CATALOG)
    probe_before = machine_probe_us()
    held = [o["name"] for o in json.loads(GRASP_REPORT.read_text())["objects"] if o["held"]]
    name = next((n for n in held if _held_by_arm(replace(params.sim, render=False), catalog, n)), None)
    if name is None:
        sys.exit(f"no object of {GRASP_REPORT} is held by the arm's scripted grasp; run the grasp_check stage")
    ticks, repeats = params.bench.ticks, params.bench.repeats
    results: dict[str, dict] = {}
    for mode in ("arm", "handheld"):
        row: dict[str, object] = {"object": name}
        for label, sim in (
            ("tactile_off", replace(params.sim, tactile=False, render=False)),
            ("tactile_on", replace(params.sim, tactile=True, render=False)),
            ("tactile_on_3cams", replace(params.sim, tactile=True, render=True)),
        ):
            rates, held = [], []
            for _ in range(repeats):  # a fresh grasp per repeat: each timing block holds the object
                env, action = _holding_env(sim, catalog, name, mode)
                grasped = action.pop("held")
                rates.append(_ticks_per_s(env, action, ticks if "cams" not in label else max(ticks // 2, 10)))
                s = env.success.update(env.data)
                held.append(bool(grasped and s.grasped and s.lifted))
                env.close()
            row[f"ticks_per_s_{label}"] = round(statistics.median(rates), 1)
            row[f"held_in_every_repeat_{label}"] = all(held)
        row["tactile_overhead_ratio"] = round(row["ticks_per_s_tactile_off"] / row["ticks_per_s_tactile_on"], 3)
        row["real_time_factor_tactile_on"] = round(row["ticks_per_s_tactile_on"] / params.sim.control_hz, 1)
        row["real_time_factor_3cams"] = round(row["ticks_per_s_tactile_on_3cams"] / params.sim.control_hz, 2)
        results[f"{mode}_holding"] = row
    report = {
        "results": results,
        "targets": {"ticks_per_s_tactile_on": 500, "ticks_per_s_tactile_on_3cams": 60},
        "meta": {
            "command": "python -m benchmarks.sim",
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, pinned to 1".strip(),
            "mujoco": version("mujoco"),
            "python": platform.python_version(),
            "image_size": [params.sim.image_height, params.sim.image_width],
            "substeps": params.sim.substeps,
            "ticks": ticks,
            "repeats": repeats,
            "statistic": "median over repeats",
            "machine_probe_us_before": probe_before,
            "machine_probe_us_after": machine_probe_us(),
        },
    }
    report["wall_time_s"] = wall_time_s()
    write_report(report, BENCH_SIM.report, BENCH_SIM.metrics, HEADLINE)
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    exit_on_error(main)

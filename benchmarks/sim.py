"""Simulation speed benchmark -> reports/bench/sim.json (one process pinned to one core).

Measures control ticks per second (30 Hz ticks of 16 physics substeps each) for:
  - `handheld_holding`: the scripted grasp has lifted a catalog object (contacts on every tick);
  - `arm_closed_hand`: arm mode at its home pose, fingers closed (arm + hand dynamics, no object
    contact: the arm cannot grasp until the IK / teleop stack exists);
each with tactile off, tactile on, and tactile on with three cameras at the default image size.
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
from pathlib import Path

import pipeline  # noqa: F401  (sets MUJOCO_GL before mujoco is first imported)
import mujoco
import numpy as np

from pipeline.config import load_params, replace
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.grasp_planner import closing_synergy, top_down_pregrasp
from pipeline.sim.objects import load_catalog

OUT = Path("reports/bench/sim.json")
CATALOG = "data/objects/catalog.parquet"
GRASP_REPORT = Path("reports/sim/grasp_check.json")  # the bench holds objects this check held


def _holding_env(sim, catalog, name: str) -> tuple[DexEnv, dict]:
    env = DexEnv(sim, catalog, EnvOptions(mode="handheld", max_time_s=1e9))
    row = catalog.row(name)
    obs, _ = env.reset(seed=0, options={"objects": [name]})
    pose = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
    env.reset(seed=0, options={"objects": [name], "hand_pose": pose})
    for k in range(40):
        env.step({"base": pose, "hand": closing_synergy(env.hand, min(1.0, (k + 1) / 30))})
    lifted = pose.copy()
    for k in range(30):
        lifted[2] = pose[2] + 0.1 * (k + 1) / 30
        obs, *_, info = env.step({"base": lifted, "hand": closing_synergy(env.hand, 1.0)})
    return env, {"base": lifted, "hand": closing_synergy(env.hand, 1.0), "held": bool(info["success"]["grasped"])}


def _arm_env(sim, catalog) -> tuple[DexEnv, dict]:
    env = DexEnv(sim, catalog, EnvOptions(mode="arm", max_time_s=1e9))
    obs, _ = env.reset(seed=0, options={"objects": [catalog.names("arm_train")[0]]})
    return env, {"arm": obs["arm_target"], "hand": closing_synergy(env.hand, 1.0)}


def _ticks_per_s(env: DexEnv, action: dict, ticks: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(ticks):
            env.step(action)
        rates.append(ticks / (time.perf_counter() - t0))
    return statistics.median(rates)


def main() -> None:
    params = load_params(sys.argv[1] if len(sys.argv) > 1 else "params.yaml")
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    catalog = load_catalog(CATALOG)
    held = [o["name"] for o in json.loads(GRASP_REPORT.read_text())["objects"] if o["held"]]
    name = next((n for n in held if _holding_env(replace(params.sim, render=False), catalog, n)[1]["held"]), None)
    if name is None:
        sys.exit(f"no object of {GRASP_REPORT} stays held in the benchmark's grasp; run the grasp_check stage")
    ticks, repeats = params.bench.ticks, params.bench.repeats
    results: dict[str, dict] = {}
    for scenario, make in (("handheld_holding", lambda s: _holding_env(s, catalog, name)), ("arm_closed_hand", lambda s: _arm_env(s, catalog))):
        row: dict[str, float | bool] = {}
        for label, sim in (
            ("tactile_off", replace(params.sim, tactile=False, render=False)),
            ("tactile_on", replace(params.sim, tactile=True, render=False)),
            ("tactile_on_3cams", replace(params.sim, tactile=True, render=True)),
        ):
            env, action = make(sim)
            if "held" in action:
                row["object_held"] = action.pop("held")
            row[f"ticks_per_s_{label}"] = round(_ticks_per_s(env, action, ticks if "cams" not in label else max(ticks // 4, 10), repeats), 1)
            env.close()
        row["tactile_overhead_ratio"] = round(row["ticks_per_s_tactile_off"] / row["ticks_per_s_tactile_on"], 3)
        row["real_time_factor_tactile_on"] = round(row["ticks_per_s_tactile_on"] / params.sim.control_hz, 1)
        row["real_time_factor_3cams"] = round(row["ticks_per_s_tactile_on_3cams"] / params.sim.control_hz, 2)
        results[scenario] = row | ({"object": name} if scenario == "handheld_holding" else {})
    report = {
        "results": results,
        "targets": {"ticks_per_s_tactile_on": 500, "ticks_per_s_tactile_on_3cams": 60},
        "meta": {
            "command": "python -m benchmarks.sim",
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, pinned to 1".strip(),
            "mujoco": mujoco.__version__,
            "python": platform.python_version(),
            "image_size": [params.sim.image_height, params.sim.image_width],
            "substeps": params.sim.substeps,
            "ticks": ticks,
            "repeats": repeats,
            "statistic": "median over repeats",
        },
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()

"""Cross-simulator parity -> reports/crosssim/parity.json (+ parity.metrics.json): MuJoCo vs PyBullet.

1. Kinematics: random joint configurations of each hand, handheld and on the UR3e; the flange, hand
   base and fingertip frames posed in both simulators (pipeline/crosssim/parity.py).
2. Grasp agreement: the grasp check's scripted handheld grasp (pipeline/rollout/grasp_check.py:
   top-down pre-grasp, closing synergy, lift, hold) of every catalog object in DexEnv and in
   BulletDexEnv, same seed, same code; two simulators agree on an object when both hold it or both
   drop it. Disagreements are listed with what each simulator measured.

    python -m benchmarks.crosssim_parity [--hand xhand] [--max-objects N] [--workers N] [--configs N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict
from functools import partial
from pathlib import Path

import numpy as np

import pipeline  # noqa: F401, I001  (sets MUJOCO_GL before mujoco is first imported)
from pipeline.artifacts import wall_time_s, write_report
from pipeline.config import GraspCheckConfig, SimConfig, replace
from pipeline.crosssim.env import BulletDexEnv
from pipeline.crosssim.parity import bullet_frames, frame_errors, mujoco_frames, random_configuration
from pipeline.errors import exit_on_error
from pipeline.parallel import map_ordered
from pipeline.params import load_params
from pipeline.paths import CATALOG
from pipeline.rollout.grasp_check import scripted_grasp
from pipeline.seeding import rng
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import cached_catalog, load_catalog

REPORT = Path("reports/crosssim/parity.json")
METRICS = Path("reports/crosssim/parity.metrics.json")
HEADLINE = ("grasp.agreement", "kinematics.max_position_error_mm")
TARGET_AGREEMENT = 0.85  # issue 13's bar
HANDHELD_POSE = (0.05, 0.02, 0.3, 0.5, -0.5, 0.5, -0.5)
ENVS = {"mujoco": DexEnv, "pybullet": BulletDexEnv}


def kinematics(hands: tuple[str, ...], n_configs: int, seed: int) -> dict:
    """Worst and median frame errors over `n_configs` random configurations per hand and mode."""
    rows = []
    for hand in hands:
        for mode in ("handheld", "arm"):
            r = rng(seed, "crosssim", "kinematics", hand, mode)
            for _ in range(n_configs):
                q = random_configuration(hand, r, mode)
                errs = frame_errors(mujoco_frames(mode, hand, q, HANDHELD_POSE), bullet_frames(mode, hand, q, HANDHELD_POSE))
                rows += [{"hand": hand, "mode": mode, "frame": f, "pos_mm": 1e3 * p, "rot_deg": np.degrees(a)} for f, (p, a) in errs.items()]
    pos = np.array([x["pos_mm"] for x in rows])
    worst = max(rows, key=lambda x: x["pos_mm"])
    return {
        "configurations": n_configs * len(hands) * 2, "frames_compared": len(rows),
        "max_position_error_mm": round(float(pos.max()), 6), "median_position_error_mm": round(float(np.median(pos)), 6),
        "max_rotation_error_deg": round(float(max(x["rot_deg"] for x in rows)), 6),
        "worst": {k: (round(v, 6) if isinstance(v, float) else v) for k, v in worst.items()},
    }  # fmt: skip


def grasp_both(sim: SimConfig, catalog_path: str, cfg: GraspCheckConfig, seed: int, name: str) -> dict:
    """The scripted grasp of `name` in each simulator: {simulator: GraspResult as dict, with seconds}."""
    catalog = cached_catalog(catalog_path)
    out = {}
    for simulator, cls in ENVS.items():
        env = cls(replace(sim, render=False, tactile=True), catalog, EnvOptions(mode="handheld", scene="single", max_time_s=60.0))
        t0 = time.perf_counter()
        try:
            out[simulator] = asdict(scripted_grasp(env, name, cfg, seed)) | {"wall_s": round(time.perf_counter() - t0, 2)}
        finally:
            env.close()
    return out


def agreement(rows: list[dict]) -> dict:
    agree = [r for r in rows if r["mujoco"]["held"] == r["pybullet"]["held"]]
    by_family: dict[str, list[int]] = {}
    for r in rows:
        f = by_family.setdefault(r["mujoco"]["family"], [0, 0])
        f[0] += int(r["mujoco"]["held"] == r["pybullet"]["held"])
        f[1] += 1
    keep = ("held", "lift_m", "slip_mm", "peak_tip_force_n", "unstable")
    return {
        "objects": len(rows), "agree": len(agree), "agreement": round(len(agree) / max(len(rows), 1), 4),
        "meets_target": len(agree) / max(len(rows), 1) >= TARGET_AGREEMENT, "target": TARGET_AGREEMENT,
        "held_mujoco": sum(r["mujoco"]["held"] for r in rows), "held_pybullet": sum(r["pybullet"]["held"] for r in rows),
        "agreement_by_family": {f: f"{a}/{t}" for f, (a, t) in sorted(by_family.items())},
        "disagreements": [
            {"name": r["mujoco"]["name"], "family": r["mujoco"]["family"]} | {s: {k: r[s][k] for k in keep} for s in ENVS}
            for r in rows if r["mujoco"]["held"] != r["pybullet"]["held"]
        ],
        "median_wall_s": {s: round(float(np.median([r[s]["wall_s"] for r in rows])), 2) for s in ENVS},
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--hand", default=None, help="hand model (default: params sim.hand)")
    ap.add_argument("--max-objects", type=int, default=0, help="first N catalog objects (0: all)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--configs", type=int, default=20, help="random joint configurations per hand and mode")
    ap.add_argument("--out", type=Path, default=REPORT)
    args = ap.parse_args()
    params = load_params(args.params)
    sim = replace(params.sim, hand=args.hand or params.sim.hand)
    catalog = load_catalog(CATALOG)
    names = catalog.names()[: args.max_objects or None]
    kin = kinematics(("xhand", "coupled6"), args.configs, params.seed)
    work = partial(grasp_both, sim, CATALOG, params.grasp_check, params.seed)
    rows = map_ordered(work, names, args.workers, desc="crosssim grasps", unit="object")
    grasp = agreement(rows)
    report = {
        "kinematics": kin, "grasp": grasp,
        "protocol": f"handheld, {sim.hand}, grasp check's scripted grasp (close {params.grasp_check.close_s} s, lift "
                    f"{params.grasp_check.lift_m} m, hold {params.grasp_check.hold_s} s), seed {params.seed}",
        "objects": rows, "wall_time_s": wall_time_s(),
    }  # fmt: skip
    metrics_path = args.out.with_name(args.out.stem + ".metrics.json")
    print(write_report(report, args.out, metrics_path, HEADLINE))


if __name__ == "__main__":
    exit_on_error(main)

"""Grasp physics check: can the hand, scripted, lift and hold each catalog object in handheld mode?"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pipeline.codegraph import code_digest
from pipeline.config import GraspCheckConfig, SimConfig, replace
from pipeline.control.grasp_planner import closing_synergy, top_down_pregrasp
from pipeline.control.ik import ArmIK
from pipeline.control.trajectory import minimum_jerk
from pipeline.rollout.collect import resumable_map
from pipeline.seeding import derive_seed
from pipeline.sim.env import DexEnv, EnvOptions, object_in_hand
from pipeline.sim.objects import Catalog, cached_catalog, load_catalog
from pipeline.sim.world import ARM_BASE_POS

APPROACH_M = 0.08
APPROACH_S = 0.6
SETTLE_S = 0.3
LIFT_S = 1.0
REACH_S = 2.0  # arm mode: from home to above the object


@dataclass(frozen=True)
class GraspResult:
    name: str
    held: bool
    lift_m: float
    slip_mm: float  # object displacement in the hand frame over the hold
    peak_tip_force_n: float
    split: str
    family: str
    unstable: str = ""  # why the physics went unstable ("" when it did not); unstable = not held


def _interp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    return a + (b - a) * minimum_jerk(t)


class _PoseDriver:
    """Turns a hand base pose target into an env action: the pose itself (handheld) or IK joints (arm)."""

    def __init__(self, env: DexEnv, obs: dict) -> None:
        self.arm = env.options.mode == "arm"
        if self.arm:
            self.ik = ArmIK(env.sim.hand, env.dt)
            self.q = obs["arm_target"].astype(float)

    def __call__(self, pose: np.ndarray) -> dict:
        if not self.arm:
            return {"base": pose}
        self.q = self.ik.solve(self.q, pose)
        return {"arm": self.q}


def grasp_trial(
    sim: SimConfig, catalog: Catalog, name: str, cfg: GraspCheckConfig, seed: int,
    on_tick: Callable[[DexEnv], None] | None = None, mode: str = "handheld",
) -> GraspResult:
    """Approach, close, lift `cfg.lift_m`, hold `cfg.hold_s`; measure what stayed in the hand.

    In `arm` mode the same hand-pose trajectory is tracked by the UR3e through QP IK, starting with a
    reach from the arm's home pose. `on_tick(env)` is called after every control tick.
    """
    env = DexEnv(replace(sim, render=False, tactile=True), catalog, EnvOptions(mode=mode, scene="single", max_time_s=60.0))
    try:
        return scripted_grasp(env, name, cfg, seed, on_tick)
    finally:
        env.close()


def scripted_grasp(
    env: DexEnv, name: str, cfg: GraspCheckConfig, seed: int, on_tick: Callable[[DexEnv], None] | None = None
) -> GraspResult:
    """Run the scripted grasp of object `name` in `env` (handheld or arm mode); the env stays open,
    holding whatever it lifted, so callers (the benchmark) can go on stepping it."""
    row = env.catalog.row(name)
    seed = derive_seed(seed, "grasp_check", name)
    obs, _ = env.reset(seed=seed, options={"objects": [name]})
    away_from_arm = obs["object_pose"][:3] - np.array(ARM_BASE_POS) if env.options.mode == "arm" else None
    pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z), away_from_arm)
    above = pregrasp.copy()
    above[2] += APPROACH_M
    if env.options.mode == "handheld":
        obs, _ = env.reset(seed=seed, options={"objects": [name], "hand_pose": above})
    drive = _PoseDriver(env, obs)
    hz = env.sim.control_hz
    peak = 0.0

    def tick(pose: np.ndarray, alpha: float) -> dict:
        nonlocal peak
        o, *_, info = env.step(drive(pose) | {"hand": closing_synergy(env.hand, alpha)})
        if "tactile_force" in o:
            peak = max(peak, float(np.linalg.norm(o["tactile_force"], axis=1).max()))
        if on_tick is not None:
            on_tick(env)
        o["_info"] = info
        return o

    if env.options.mode == "arm":  # reach the approach pose from home
        start = obs["ee_pose"].astype(float)
        n = int(REACH_S * hz)
        for k in range(n):
            obs = tick(np.concatenate([_interp(start[:3], above[:3], (k + 1) / n), above[3:]]), 0.0)
        for _ in range(int(SETTLE_S * hz)):
            obs = tick(above, 0.0)
    n = int(APPROACH_S * hz)
    for k in range(n):
        obs = tick(_interp(above, pregrasp, (k + 1) / n), 0.0)
    n = int(cfg.close_s * hz)
    for k in range(n):
        obs = tick(pregrasp, (k + 1) / n)
    for _ in range(int(SETTLE_S * hz)):
        obs = tick(pregrasp, 1.0)
    start_z = float(obs["object_pose"][2])
    lifted = pregrasp.copy()
    lifted[2] += cfg.lift_m
    n = int(LIFT_S * hz)
    for k in range(n):
        obs = tick(_interp(pregrasp, lifted, (k + 1) / n), 1.0)
    rel0 = object_in_hand(obs)
    for _ in range(int(cfg.hold_s * hz)):
        obs = tick(lifted, 1.0)
    rel1 = object_in_hand(obs)
    lift = float(obs["object_pose"][2]) - start_z
    grasped = bool(obs["_info"]["success"]["grasped"])
    unstable = obs["_info"]["physics"]["reason"]
    return GraspResult(
        name=name, held=bool(grasped and lift >= cfg.held_min_lift_m and not unstable), lift_m=round(lift, 4),
        slip_mm=round(1000 * float(np.linalg.norm(rel1 - rel0)), 3), peak_tip_force_n=round(peak, 3),
        split=str(row.split), family=str(row.family), unstable=unstable,
    )  # fmt: skip


def _worker(args: tuple) -> dict:
    sim, catalog_path, name, cfg, seed = args
    return asdict(grasp_trial(sim, cached_catalog(catalog_path), name, cfg, seed))


def run_grasp_check(sim: SimConfig, catalog_path: Path, cfg: GraspCheckConfig, seed: int, workers: int, staging: str | Path) -> dict:
    """Every catalog object (or the first `cfg.max_objects`), in `workers` processes; finished trials
    are kept in `staging`, so an interrupted check resumes."""
    catalog = load_catalog(catalog_path)
    names = catalog.names()
    if cfg.max_objects:
        names = names[: cfg.max_objects]
    jobs = [(sim, str(catalog_path), n, cfg, seed) for n in names]
    rows = resumable_map(_worker, jobs, workers, staging, "grasp check", code_digest(__name__), unit="object")
    held = [r for r in rows if r["held"]]
    by_family: dict[str, list[int]] = {}
    for r in rows:
        by_family.setdefault(r["family"], [0, 0])
        by_family[r["family"]][0] += int(r["held"])
        by_family[r["family"]][1] += 1
    return {
        "summary": {
            "objects": len(rows),
            "held": len(held),
            "held_fraction": round(len(held) / max(len(rows), 1), 4),
            "median_slip_mm_held": round(float(np.median([r["slip_mm"] for r in held])), 3) if held else None,
            "median_peak_tip_force_n": round(float(np.median([r["peak_tip_force_n"] for r in rows])), 3),
            "sim_unstable": sum(bool(r["unstable"]) for r in rows),
        },
        "held_by_family": {f: f"{h}/{t}" for f, (h, t) in sorted(by_family.items())},
        "sim_unstable_objects": {r["name"]: r["unstable"] for r in rows if r["unstable"]},
        "protocol": f"handheld, scripted top-down pre-grasp, close {cfg.close_s}s, lift {cfg.lift_m} m, hold {cfg.hold_s} s",
        "objects": rows,
    }

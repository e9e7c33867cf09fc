"""The early arm-hand check (issue 11, section 7): can a compact VLA learn arm-hand pick-and-place from
about 60 demonstrations on this CPU at all?

DexVLA with the Arm-Hand Feature Enhancement on and no tactile, fine-tuned from the base model on the
successful sessions of data/teleop_demo/shared_autonomy, drives both the UR3e (joint targets, the
first 6 action dims) and the hand (the rest) in closed-loop pick-and-place. A trial is the pick_place
scene of one `arm_train` object with a seed of its own (stream `pi_uni_probe`, disjoint from every
collection seed); it succeeds when the object comes to rest inside the target region with the hand
let go (`placed`), physics stable, within `max_time_s`. The cameras render only on the ticks where
the policy plans. A measurement, not a target.

Two references on the same trials, both given privileged state instead of images:
- `SCRIPTED`: the scripted expert that made the demonstrations (the simulated VR operator with the
  force-adaptive copilot), which reads the object pose from the simulator: a ceiling for the trial set;
- `STATE`: a learned policy (pipeline/policies/state_policy.py) behaviour-cloned from the same
  sessions with the same held-out episodes, given the object's pose at the start and the target
  region from the simulator in place of the cameras. It separates learning the task from learning
  to see it: the VLA against it is the cost of vision at this data size.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.codegraph import code_digest
from pipeline.config import PiUniProbeConfig, SimConfig, TeleopDemoConfig
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.slots import GuardedPolicy
from pipeline.data.read import episode_rows, open_dataset
from pipeline.data.schema import ACTION, OBS_STATE
from pipeline.eval.stats import paired_comparison, rate_summary
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.vr_operator import sample_params as vr_params
from pipeline.paths import PI_UNI_PROBE_MODEL, DatasetPaths
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.lerobot_slot import ARM_DOF, ArmView, HandView, load_policy
from pipeline.policies.state_policy import StatePolicy, privileged_inputs
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.rollout.pick_place import PickPlaceSpec, run_pick_place, task_text
from pipeline.seeding import derive_seed, rng
from pipeline.sim.env import DexEnv, EnvOptions, object_in_hand
from pipeline.sim.objects import Catalog, cached_catalog
from pipeline.teleop.mapping import MappingLimits

STREAM = "pi_uni_probe"
POLICY, SCRIPTED, STATE = "pi_uni_probe", "scripted_expert", "privileged_state"  # the rows' `policy`
STATE_MODEL = Path(PI_UNI_PROBE_MODEL) / "privileged_state"  # beside the VLA's checkpoints


def policy_config(cfg: PiUniProbeConfig, layout: dict) -> DexVLAConfig:
    """The probe's policy: the enhancement on, no tactile, every camera, SFT (frozen vision, bf16 where
    the CPU has it), `cfg`'s learning rate, schedule and dropout, on the base model's `layout`."""
    return DexVLAConfig(cameras=None, tactile="none", feature_enhancement=True, freeze_vision=True, train_autocast="auto",
                        optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps, dropout=cfg.dropout, device="cpu", **layout)  # fmt: skip


@dataclass(frozen=True)
class ProbeTrial:
    index: int
    object: str
    seed: int


def plan_probe(cfg: PiUniProbeConfig, catalog: Catalog, seed: int) -> list[ProbeTrial]:
    """`cfg.trials` trials cycling over the split's objects in a seeded order (every object equally often, +-1)."""
    names = catalog.names(cfg.split)
    order = [names[int(i)] for i in rng(seed, STREAM, "order").permutation(len(names))]
    return [ProbeTrial(k, order[k % len(order)], derive_seed(seed, STREAM, order[k % len(order)], k // len(order))) for k in range(cfg.trials)]


def run_trial(sim: SimConfig, catalog_path: str, policy_path: str, max_time_s: float, trial: ProbeTrial, state: bool = False) -> dict[str, Any]:
    """One closed-loop trial: the policy drives arm and hand from the ready pose; stops once placed.
    `state`: `policy_path` is a privileged-state policy (no camera is rendered), else a LeRobot VLA."""
    env = DexEnv(replace(sim, render=not state, tactile=True), cached_catalog(catalog_path),
                 EnvOptions(mode="arm", scene="pick_place", max_time_s=max_time_s + 5))  # fmt: skip
    try:
        obs, _ = env.reset(seed=derive_seed(trial.seed, "scene"), options={"objects": [trial.object]})
        if state:
            shared: Any = StatePolicy(policy_path, privileged_inputs(obs["object_pose"], env.layout.target_region))
        else:
            shared = load_policy(policy_path, task_text(trial.object), seed=trial.seed)  # one chunk queue for both limbs
        n_hand = env.hand.n_actuators
        arm = GuardedPolicy(ArmView(shared, n_hand), ARM_DOF, "arm_target")
        hand = GuardedPolicy(HandView(shared, n_hand), n_hand, "hand_target")
        arm.reset(trial.seed)
        start = obs["object_pose"][:3].astype(float).copy()
        ticks, first = int(round(max_time_s * sim.control_hz)), {}
        info: dict[str, Any] = {}
        for tick in range(ticks):
            command = {"arm": arm.act(obs), "hand": hand.act(obs)}
            env.render_images = shared.reads_observation()  # the next observation is rendered only if the policy will plan on it
            obs, _, _, _, info = env.step(command)
            s = info["success"]
            for key in ("grasped", "lifted", "placed"):
                if s[key] and key not in first:
                    first[key] = round((tick + 1) / sim.control_hz, 3)
            if s["placed"] or info["physics"]["unstable"]:
                break
        end = obs["object_pose"][:3].astype(float)
        unstable = bool(info["physics"]["unstable"])
        return {
            "index": trial.index, "object": trial.object, "seed": trial.seed, "success": bool(info["success"]["placed"]) and not unstable,
            "sim_unstable": unstable, "first_s": first, "grasped_ever": "grasped" in first, "lifted_ever": "lifted" in first,
            "object_moved_m": round(float(np.linalg.norm(end[:2] - start[:2])), 4),
            "object_in_hand_m": round(float(np.linalg.norm(object_in_hand(obs))), 4), "duration_s": round((tick + 1) / sim.control_hz, 3),
            "rejected_actions": int(arm.rejected + hand.rejected),
        }  # fmt: skip
    finally:
        env.close()


def run_scripted_trial(sim: SimConfig, catalog_path: str, limits: MappingLimits, max_time_s: float, ranges: dict[str, Any],
                       trial: ProbeTrial) -> dict[str, Any]:  # fmt: skip
    """The same trial by the scripted expert (simulated VR operator, force-adaptive copilot: privileged state)."""
    r = rng(trial.seed, "scripted_expert")
    spec = PickPlaceSpec(trial.index, "shared", trial.object, 0, trial.seed, vr_params(r, ranges["operator"]),
                         controller_params(r, ranges["controller"]), HandTeleopParams(), TeleopDemoConfig().log_epoch)  # fmt: skip
    m = run_pick_place(sim, cached_catalog(catalog_path), spec, limits, max_time_s).meta
    s, unstable = m["signals"], bool(m["health"]["unstable"])
    return {
        "index": trial.index, "object": trial.object, "seed": trial.seed, "success": bool(m["success"]), "sim_unstable": unstable,
        "grasped_ever": bool(s.get("held")), "lifted_ever": bool(s.get("held")),  # held: grasped and lifted for a while (latched)
        "object_moved_m": None, "duration_s": m["duration_s"], "rejected_actions": 0,
    }  # fmt: skip


def failure_mode(row: dict[str, Any]) -> str:
    """What a failed trial shows, from its signals: never touched, touched but never grasped, grasped
    but never lifted, lifted but not placed (dropped or carried elsewhere), or unstable physics."""
    if row["success"]:
        return "placed"
    if row["sim_unstable"]:
        return "sim_unstable"
    if row["lifted_ever"]:
        return "lifted, not placed"
    if row["grasped_ever"]:
        return "grasped, never lifted"
    moved = row.get("object_moved_m")
    if moved is None:
        return "never lifted"
    return "pushed, never grasped" if moved > 0.01 else "never reached the object"


def evaluate_probe(
    sim: SimConfig, catalog_path: str | Path, policy_path: str | Path, cfg: PiUniProbeConfig, trials: list[ProbeTrial], limits: MappingLimits,
    ranges: dict[str, Any], workers: int, staging: str | Path, state_path: str | Path | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every trial by the policy, the scripted expert and (with `state_path`) the privileged-state policy,
    in parallel workers, kept in `staging` as it finishes (salted with the code and the checkpoints).
    `ranges`: {"operator": ..., "controller": ...}."""
    models = [Path(policy_path), *([Path(state_path)] if state_path is not None else [])]
    files = sorted(p for m in models for p in m.rglob("*") if p.is_file())
    salt = code_digest(__name__, "pipeline.policies.lerobot_slot", "pipeline.policies.state_policy", "pipeline.rollout.pick_place") + file_digest(*files)
    jobs = [(POLICY, (sim, str(catalog_path), str(policy_path), cfg.max_time_s, t)) for t in trials]
    jobs += [(SCRIPTED, (sim, str(catalog_path), limits, cfg.max_time_s, ranges, t)) for t in trials]
    if state_path is not None:
        jobs += [(STATE, (sim, str(catalog_path), str(state_path), cfg.max_time_s, t, True)) for t in trials]
    rows = resumable_map(_job, jobs, workers, staging, "pi_uni probe", salt)
    return [r | {"policy": name, "failure_mode": failure_mode(r)} for (name, _), r in zip(jobs, rows, strict=True)]


def _job(job: tuple[str, tuple]) -> dict[str, Any]:
    name, args = job
    return run_scripted_trial(*args) if name == SCRIPTED else run_trial(*args)


REFERENCES = {
    SCRIPTED: "the simulated VR operator and force-adaptive copilot that made the demonstrations: privileged state",
    STATE: ("an MLP behaviour-cloned from the same sessions (same held-out episodes) given the object's start pose and the "
            "target region from the simulator instead of images (pipeline/policies/state_policy.py)"),
}  # fmt: skip


def summarise_probe(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The policy's success (Wilson 95 %) and failure modes, each reference's on the same trials, McNemar against the policy."""
    by = {name: [r for r in rows if r["policy"] == name] for name in (POLICY, *REFERENCES)}
    modes = lambda rs: dict(Counter(r["failure_mode"] for r in rs).most_common())  # noqa: E731
    ours = by[POLICY]
    report: dict[str, Any] = {"success": rate_summary(sum(r["success"] for r in ours), len(ours)), "failure_modes": modes(ours),
                              "sim_unstable": sum(r["sim_unstable"] for r in rows)}  # fmt: skip
    for name, what in REFERENCES.items():
        if by[name]:
            report[name] = {
                "success": rate_summary(sum(r["success"] for r in by[name]), len(by[name])), "failure_modes": modes(by[name]),
                "mcnemar_vs_policy": paired_comparison({r["index"]: r["success"] for r in ours}, {r["index"]: r["success"] for r in by[name]}),
                "what": what,
            }  # fmt: skip
    return report


def privileged_frames(sim: SimConfig, catalog_path: str | Path, data: DatasetPaths, episodes: list[int]) -> dict[str, np.ndarray]:
    """The privileged-state policy's training frames of `episodes`: observation.state and action from the
    dataset (no video decoded), and each episode's privileged inputs from the simulator: its scene reset
    with the session's seed and object, as the session began (pipeline/rollout/pick_place.py)."""
    rows = episode_rows(data.root)
    table = open_dataset(data).hf_dataset.with_format("numpy", columns=["episode_index", "frame_index", OBS_STATE, ACTION])[:]
    keep = np.isin(table["episode_index"], episodes)
    order = np.flatnonzero(keep)[np.lexsort((table["frame_index"][keep], table["episode_index"][keep]))]
    episode_index = table["episode_index"][order]
    env = DexEnv(replace(sim, render=False, tactile=False), cached_catalog(catalog_path), EnvOptions(mode="arm", scene="pick_place"))
    try:
        start = {}
        for e in episodes:
            obs, _ = env.reset(seed=derive_seed(rows[e]["seed"], "scene"), options={"objects": [rows[e]["object_name"]]})
            start[e] = privileged_inputs(obs["object_pose"], env.layout.target_region)
    finally:
        env.close()
    return {"state": np.asarray(table[OBS_STATE][order], dtype=np.float32), "action": np.asarray(table[ACTION][order], dtype=np.float32),
            "episode_index": episode_index, "privileged": np.stack([start[int(e)] for e in episode_index])}  # fmt: skip

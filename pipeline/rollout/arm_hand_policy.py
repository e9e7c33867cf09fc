"""One closed-loop pick-and-place trial of an end-to-end arm-hand policy: it drives both the UR3e and the
hand from the ready pose, the arm's actions in the policy's own action space (pipeline/control/action_space.py).

Policies: a LeRobot checkpoint (pi_uni: DexVLA, cameras, language and state; its action space is in its
action names) or a privileged-state policy folder (pipeline/policies/state_policy.py: simulator state, no
camera). Both are shared by the arm and the hand slot, one action per tick. A trial is the pick_place
scene of one object with a seed and a target side of its own; it succeeds when the object comes to rest
inside the target region with the hand let go (`placed`), physics stable, within `max_time_s`. The
cameras render only on the ticks where the policy plans, and the taxels are read only if it asks.
`scripted_trial` runs the same trial by the system that collected the demonstrations (the simulated VR
operator with the DexGrasp-VLA copilot): the ceiling of a trial set.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.config import SimConfig
from pipeline.control.action_space import ArmActuation, SpaceArmPolicy, space_of
from pipeline.control.slots import GuardedPolicy
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.vr_operator import VROperatorParams
from pipeline.control.force_adaptive import ForceAdaptiveParams
from pipeline.policies.lerobot_slot import ARM_DOF, ArmView, HandView, load_policy
from pipeline.policies.state_policy import StatePolicy
from pipeline.rollout.pick_place import PickPlaceSpec, run_pick_place, task_text
from pipeline.seeding import derive_seed
from pipeline.sim.env import CameraOcclusion, DexEnv, EnvOptions, object_in_hand
from pipeline.sim.objects import cached_catalog
from pipeline.teleop.mapping import MappingLimits

POLICY_KINDS = ("lerobot", "privileged")


@dataclass(frozen=True)
class PickPlaceTrial:
    """One paired trial: every policy meets the same scene (`seed`, `object`, `target_side`)."""

    index: int
    split: str
    object: str
    seed: int
    target_side: int


def _policy(kind: str, path: str, trial: PickPlaceTrial, env: DexEnv) -> tuple[Any, str]:
    """The shared policy object and its action space."""
    if kind == "privileged":
        row = env.catalog.row(trial.object)
        p = StatePolicy(path, env.layout.target_region, (row.size_x, row.size_y, row.size_z))
        return p, p.action_space
    if kind != "lerobot":
        raise ValueError(f"unknown policy kind {kind!r}; known: {', '.join(POLICY_KINDS)}")
    p = load_policy(path, task_text(trial.object), seed=trial.seed)
    names = list(getattr(p.policy.config, "action_feature_names", None) or [])
    return p, space_of(names[:ARM_DOF]) if names else "joint_abs"


def policy_trial(
    sim: SimConfig, catalog_path: str | Path, kind: str, path: str | Path, trial: PickPlaceTrial, max_time_s: float,
    occlusion: tuple[CameraOcclusion, ...] = (),
) -> dict[str, Any]:  # fmt: skip
    """The trial by the policy at `path` (`kind`: lerobot | privileged); its row: success, when the grasp,
    lift and placement first happened, how far the object moved and ended from the hand, the action space."""
    env = DexEnv(replace(sim, render=kind == "lerobot", tactile=True), cached_catalog(catalog_path),
                 EnvOptions(mode="arm", scene="pick_place", max_time_s=max_time_s + 5, camera_occlusion=occlusion))  # fmt: skip
    env.defer_tactile = True  # read only if the policy asks
    try:
        obs, _ = env.reset(seed=derive_seed(trial.seed, "scene"), options={"objects": [trial.object], "target_side": trial.target_side})
        shared, space = _policy(kind, str(path), trial, env)
        n_hand = env.hand.n_actuators
        arm = GuardedPolicy(SpaceArmPolicy(ArmView(shared, n_hand), ArmActuation(space, sim.hand, sim.control_hz)), ARM_DOF, "arm_target", stream=True)
        hand = GuardedPolicy(HandView(shared, n_hand), n_hand, "hand_target")
        arm.reset(trial.seed)
        start = obs["object_pose"][:3].astype(float).copy()
        first: dict[str, float] = {}
        info: dict[str, Any] = {}
        tick = 0
        for tick in range(int(round(max_time_s * sim.control_hz))):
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
            "index": trial.index, "split": trial.split, "object": trial.object, "seed": trial.seed, "target_side": trial.target_side,
            "success": bool(info["success"]["placed"]) and not unstable, "sim_unstable": unstable, "first_s": first,
            "grasped_ever": "grasped" in first, "lifted_ever": "lifted" in first, "object_moved_m": round(float(np.linalg.norm(end[:2] - start[:2])), 4),
            "object_in_hand_m": round(float(np.linalg.norm(object_in_hand(obs))), 4), "duration_s": round((tick + 1) / sim.control_hz, 3),
            "rejected_actions": int(arm.rejected + hand.rejected), "action_space": space,
            "occluded_from_s": None if not occlusion or env.grasp_start_s is None else round(env.grasp_start_s, 3),
        }  # fmt: skip
    finally:
        env.close()


def scripted_trial(
    sim: SimConfig, catalog_path: str | Path, limits: MappingLimits, copilot_path: str, max_time_s: float, trial: PickPlaceTrial,
) -> dict[str, Any]:  # fmt: skip
    """The same trial by the simulated VR operator (default traits, no noise) with the DexGrasp-VLA copilot at
    `copilot_path`: privileged object pose for the operator, the wrist camera for the copilot."""
    operator = dataclasses.replace(VROperatorParams(), round_grasp_along_reach=True)
    spec = PickPlaceSpec(trial.index, "shared", trial.object, 0, trial.seed, operator, ForceAdaptiveParams(), HandTeleopParams(),
                         "1970-01-01T00:00:00Z", copilot="lerobot" if copilot_path else "force_adaptive", copilot_path=copilot_path,
                         target_side=trial.target_side)  # fmt: skip
    m = run_pick_place(replace(sim, cameras=("wrist",)), cached_catalog(catalog_path), spec, limits, max_time_s, render=bool(copilot_path)).meta
    s, unstable = m["signals"], bool(m["health"]["unstable"])
    return {
        "index": trial.index, "split": trial.split, "object": trial.object, "seed": trial.seed, "target_side": trial.target_side,
        "success": bool(m["success"]), "sim_unstable": unstable, "grasped_ever": bool(s.get("held")), "lifted_ever": bool(s.get("held")),
        "object_moved_m": None, "duration_s": m["duration_s"], "rejected_actions": 0, "operator_attempts": m["attempts"],
    }  # fmt: skip

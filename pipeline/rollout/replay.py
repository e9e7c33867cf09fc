"""Open-loop replay of recorded pick-and-place sessions: the gate a dataset passes before any policy
learned from it is believed (ARCHITECTURE.md, "Learnable problems before big models").

A session's recorded actions, fed back at 30 Hz from the same scene with nothing closing the loop,
must place the object again. The arm replays in an action space (pipeline/control/action_space.py):
`joint_abs` sends the recorded joint targets, `ee_delta` moves a hand target by the recorded
increments through the IK, as a policy in that space would, with the recorded DART perturbation added
back to the executed target (the disturbance the session had, not part of its labels). A replay that fails in a space says its
labels do not carry the task (an off-by-one, a wrong frame, a lag folded into the label); a
replay that fails in every space says the session itself was marginal (a grasp that barely held).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.config import SimConfig
from pipeline.control.action_space import ArmActuation, encode
from pipeline.data.episodes import EpisodeMeta
from pipeline.data.schema import ACTION, EE_PERTURBATION, EE_TARGET, OBS_EE_POSE, OBS_STATE
from pipeline.seeding import derive_seed
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import cached_catalog

SETTLE_S = 1.0  # after the last recorded action, held this long before the outcome is read


def replay_session(sim: SimConfig, catalog_path: str | Path, space: str, meta: EpisodeMeta, frames: dict[str, np.ndarray]) -> dict[str, Any]:
    """Replay one session (`meta`: its object, seed and target side; `frames`: its arm_hand frames)
    with the arm in `space`; returns {"placed", "object_error_m"} (the object's final distance from where
    the recording left it)."""
    arm_dof = 6
    state, action = np.asarray(frames[OBS_STATE]), np.asarray(frames[ACTION])
    arm = encode(space, action[:, :arm_dof], state[:, :arm_dof], frames[OBS_EE_POSE], frames[EE_TARGET])
    perturbation = np.asarray(frames[EE_PERTURBATION], dtype=float)
    hand = action[:, arm_dof:]
    hold = arm[-1] if space == "joint_abs" else np.zeros(arm_dof)
    env = DexEnv(replace(sim, render=False, tactile=False), cached_catalog(catalog_path),
                 EnvOptions(mode="arm", scene="pick_place", max_time_s=len(hand) / sim.control_hz + SETTLE_S + 5))  # fmt: skip
    try:
        side = meta.params.get("target_side")
        obs, _ = env.reset(seed=derive_seed(meta.seed, "scene"), options={"objects": [meta.object_name], "target_side": side})
        actuation = ArmActuation(space, sim.hand, sim.control_hz)
        actuation.reset(obs["arm_target"])
        info: dict[str, Any] = {}
        for t in range(len(hand) + int(round(SETTLE_S * sim.control_hz))):
            k = min(t, len(hand) - 1)
            arm_t = actuation.commands(obs, arm[t], perturbation[t]) if t < len(hand) else actuation.commands(obs, hold)
            obs, _, _, _, info = env.step({"arm": arm_t, "hand": hand[k]})
        end = np.asarray(frames["privileged.object_pose"][-1][:3], dtype=float) if "privileged.object_pose" in frames else None
        error = None if end is None else round(float(np.linalg.norm(obs["object_pose"][:3].astype(float) - end)), 4)
        return {"placed": bool(info["success"]["placed"]) and not info["physics"]["unstable"], "object_error_m": error}
    finally:
        env.close()

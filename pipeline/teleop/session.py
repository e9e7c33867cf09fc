"""The teleop loop: the arm slot (operator, policy, or policy with operator takeover) and the hand slot
(copilot or the operator's hand tracking) drive the simulated env in arm mode, tick by tick.

Per 30 Hz env tick the arm slot turns its input into (k, 6) joint commands (an operator: three
90 Hz samples through the mapping and the IK, applied across the tick as DexEnv's arm stream), the
hand slot acts once, and every stream goes to the session recorder (MCAP) when one is given. The
loop returns the 30 Hz frames of the arm_hand dataset schema, provenance and intervention per
frame, and the takeover / hand-back events.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.data.recording import arm_hand_frame, stack_frames
from pipeline.sim.env import DexEnv
from pipeline.teleop.arm_slot import ArmSlot
from pipeline.teleop.copilot import HandSlot, hand_is_open
from pipeline.teleop.messages import HAND_STILL_RAD_S, OperatorView


@dataclass
class SessionResult:
    frames: dict[str, np.ndarray]  # arm_hand schema features -> (T, ...) arrays
    meta: dict[str, Any] = field(default_factory=dict)


def operator_view(env: DexEnv, obs: dict, t: float, prev_hand_q: np.ndarray) -> OperatorView:
    """What an operator watching the robot sees at tick time `t`."""
    open_pose = env.hand.open_targets()
    speed = float(np.abs(obs["hand_qpos"] - prev_hand_q).max()) * env.sim.control_hz
    is_open = hand_is_open(obs["hand_qpos"], open_pose)
    return OperatorView(
        t=t, ee_pose=obs["ee_pose"].astype(float), object_pose=obs["object_pose"].astype(float),
        target_region=env.layout.target_region if env.layout else None,
        hand_closed=speed < HAND_STILL_RAD_S and not is_open, hand_open=is_open,
    )  # fmt: skip


def rejected(arm: ArmSlot, hand: HandSlot) -> dict[str, int]:
    """Commands the slots' own guards replaced (operator samples with NaN, policy actions with NaN)."""
    return {name: int(slot.rejected) for name, slot in (("arm", arm), ("hand", hand)) if slot.rejected}


def run_session(
    env: DexEnv, obs: dict, arm: ArmSlot, hand: HandSlot, recorder: Any = None, max_time_s: float = 30.0,
) -> SessionResult:  # fmt: skip
    """Run one session from `obs` (just after `env.reset`) until the arm slot is done (the simulated
    operator finished its task, a replayed log ended) or `max_time_s`."""
    cameras = tuple(c for c in env.sim.cameras if f"image_{c}" in obs)
    region = env.layout.target_region if env.layout else None
    rows: list[dict[str, np.ndarray]] = []
    events: list[dict[str, Any]] = []
    prev_q = obs["hand_qpos"].copy()
    stale = 0
    tick, t, info = 0, 0.0, {}
    while t < max_time_s - 1e-9 and not arm.done:
        view = operator_view(env, obs, t, prev_q)
        prev_q = obs["hand_qpos"].copy()
        a = arm.tick(obs, view, recorder)
        hand_cmd = hand.act(obs, a)
        stale += a.stale
        if a.event is not None:
            events.append({"frame": tick, "t_s": round(t, 6), "event": a.event})
            if recorder is not None:
                recorder.event(t, a.event)
        if recorder is not None:
            recorder.tick(t, obs, a.commands[0], hand_cmd, int(a.source), int(hand.source), a.intervention, a.target, a.perturbation)
        rows.append(arm_hand_frame(obs, a.commands[0], hand_cmd, a.source, hand.source, a.intervention, cameras, a.target, region, a.perturbation))
        obs, _, _, _, info = env.step({"arm": a.commands, "hand": hand_cmd})
        tick += 1
        t = tick / env.sim.control_hz
    health = info.get("physics", {"unstable": False}) | {"rejected_commands": info.get("rejected_commands", {}) | rejected(arm, hand)}
    meta = {
        "duration_s": round(t, 4), "frames": len(rows), "stale_samples": stale, "anchors": arm.anchors,
        "events": events, "success": info.get("success", {}), "health": health,
    }  # fmt: skip
    return SessionResult(stack_frames(rows), meta)

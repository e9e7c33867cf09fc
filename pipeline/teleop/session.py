"""The teleop loop: operator input, relative motion mapping and QP IK at 90 Hz; the hand (copilot or
the operator's hand tracking) and recording at 30 Hz; all against the simulated env in arm mode.

Per 30 Hz env tick the loop reads three input samples. Each goes through the mapping (clutch,
workspace, speed limits) to a hand target pose and through the IK to an arm joint command; the
three commands are applied across the tick (DexEnv's (k, 6) arm stream). A missing sample (a stale
live stream) releases the clutch: the target holds, the arm holds, and the next engage re-anchors.
The hand acts once per tick. Every stream goes to the session recorder (MCAP) when one is given,
and the loop returns the 30 Hz frames of the arm_hand dataset schema.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.control.ik import ArmIK
from pipeline.data.schema import ACTION, ARM_SOURCE, HAND_SOURCE, INTERVENTION, Source
from pipeline.rollout.hand_demo import CLOSED_SPEED
from pipeline.sim.env import DexEnv
from pipeline.teleop.copilot import HandCopilot, hand_is_open
from pipeline.teleop.mapping import MappingLimits, RelativeMotionMapping
from pipeline.teleop.messages import OperatorInput, OperatorView, VRSample



class ArmTeleop:
    """One input sample -> one arm joint command: relative motion mapping, then QP IK."""

    def __init__(self, ik: ArmIK, limits: MappingLimits, q0: np.ndarray, rate_hz: float) -> None:
        self.ik = ik
        self.mapping = RelativeMotionMapping(limits, 1.0 / rate_hz)
        self.q = np.asarray(q0, dtype=float).copy()

    def command(self, sample: VRSample | None, ee_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(6,) joint command and the (7,) mapped target pose (None until the first engage)."""
        if sample is None:
            target = self.mapping.update(None, False, ee_pose)
        else:
            target = self.mapping.update(sample.pose, sample.buttons.engage, ee_pose)
        if target is not None:
            self.q = self.ik.solve(self.q, target)
        return self.q.copy(), target


@dataclass
class SessionResult:
    frames: dict[str, np.ndarray]  # arm_hand schema features -> (T, ...) arrays
    meta: dict[str, Any] = field(default_factory=dict)


def frame(obs: dict, arm: np.ndarray, hand: np.ndarray, arm_source: Source, hand_source: Source, intervention: bool, cameras: tuple[str, ...]) -> dict[str, np.ndarray]:
    """One 30 Hz frame of the arm_hand schema from an observation and the actions issued at it."""
    out = {
        "observation.state": np.concatenate([obs["arm_qpos"], obs["hand_qpos"]]).astype(np.float32),
        "observation.effort": obs["hand_effort"].astype(np.float32),
        "observation.tactile.raw": obs["tactile_raw"],
        "observation.tactile.force": obs["tactile_force"],
        "observation.tactile.slip": obs["tactile_slip"],
        ACTION: np.concatenate([arm, hand]).astype(np.float32),
        ARM_SOURCE: np.array([int(arm_source)], dtype=np.int64),
        HAND_SOURCE: np.array([int(hand_source)], dtype=np.int64),
        INTERVENTION: np.array([int(intervention)], dtype=np.int64),
    }
    for cam in cameras:
        out[f"observation.images.{cam}"] = obs[f"image_{cam}"]
    return out


def run_session(
    env: DexEnv, obs: dict, operator: OperatorInput, copilot: HandCopilot | None, ik: ArmIK, limits: MappingLimits,
    recorder: Any = None, max_time_s: float = 30.0, realtime: bool = False,
) -> SessionResult:  # fmt: skip
    """Run one session from `obs` (just after `env.reset`) until the operator is done (`operator.done`:
    the simulated operator's task, the end of a replayed log) or `max_time_s`. `copilot` None means full teleoperation: the hand follows the
    samples' `hand` joints. `realtime` paces the loop to the wall clock (a live operator)."""
    sub = max(1, int(round(operator.rate_hz / env.sim.control_hz)))
    arm = ArmTeleop(ik, limits, obs["arm_target"], operator.rate_hz)
    cameras = tuple(c for c in env.sim.cameras if f"image_{c}" in obs)
    hand_source = Source.COPILOT if copilot is not None else Source.TELEOP
    open_pose = env.hand.open_targets()
    hand_cmd = obs["hand_target"].astype(float)
    rows: list[dict[str, np.ndarray]] = []
    prev_q = obs["hand_qpos"].copy()
    stale = 0
    tick, t, info = 0, 0.0, {}
    wall0 = time.perf_counter()
    while t < max_time_s - 1e-9 and not getattr(operator, "done", False):
        speed = float(np.abs(obs["hand_qpos"] - prev_q).max()) * env.sim.control_hz
        prev_q = obs["hand_qpos"].copy()
        view = OperatorView(
            t=t, ee_pose=obs["ee_pose"].astype(float), object_pose=obs["object_pose"].astype(float),
            target_region=env.layout.target_region if env.layout else None,
            hand_closed=speed < CLOSED_SPEED and not hand_is_open(obs["hand_qpos"], open_pose),
            hand_open=hand_is_open(obs["hand_qpos"], open_pose),
        )  # fmt: skip
        commands, release, hand_in = [], False, None
        for j in range(sub):
            ts = t + j / operator.rate_hz
            if realtime:
                time.sleep(max(0.0, wall0 + ts - time.perf_counter()))
            sample = operator.read(dataclasses.replace(view, t=ts))
            stale += sample is None
            q, target = arm.command(sample, view.ee_pose)
            commands.append(q)
            if sample is not None:
                release |= sample.buttons.release
                hand_in = sample.hand if sample.hand is not None else hand_in
            if recorder is not None:
                recorder.vr_sample(ts, sample)
                recorder.arm_command(ts, q, target, arm.mapping.engaged)
        if copilot is not None:
            hand_cmd = copilot.act(obs, release)
        elif hand_in is not None:
            hand_cmd = np.asarray(hand_in, dtype=float)
        if recorder is not None:
            recorder.tick(t, obs, commands[0], hand_cmd, int(Source.OPERATOR), int(hand_source), False)
        rows.append(frame(obs, commands[0], hand_cmd, Source.OPERATOR, hand_source, False, cameras))
        obs, _, _, _, info = env.step({"arm": np.stack(commands), "hand": hand_cmd})
        tick += 1
        t = tick / env.sim.control_hz
    frames = {k: np.stack([r[k] for r in rows]) for k in rows[0]} if rows else {}
    meta = {
        "duration_s": round(t, 4), "frames": len(rows), "stale_samples": stale, "anchors": arm.mapping.anchors,
        "success": info.get("success", {}),
    }  # fmt: skip
    return SessionResult(frames, meta)

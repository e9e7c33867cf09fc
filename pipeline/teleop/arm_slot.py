"""The arm slot of the teleop loop, the mirror of the hand slot: who commands the arm at each tick.

- `OperatorArm`: the operator, through the relative motion mapping and QP IK at the input's rate
  (90 Hz VR samples, three per 30 Hz tick). Frames are labelled `Source.OPERATOR`.
- `PolicyArm`: an ArmPolicy (pipeline/control/slots.py) from the observation. `Source.POLICY`.
- `TakeoverArm`: a policy drives while an operator watches. Pressing the clutch (engage) takes
  over: from that tick the operator drives from where the policy left the arm, and frames are
  `Source.OPERATOR` with `provenance.intervention` = 1. Pressing `handback` gives the arm back to
  the policy. Both are events: `ArmTick.event`, the session log's /events and the episode metadata.

Each `tick(obs, view, recorder)` returns an `ArmTick`: the (k, 6) joint commands for this tick
(DexEnv spreads them over the tick's physics substeps) and what the hand slot and the recording
need to know about the operator.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pipeline.control.ik import ArmIK
from pipeline.control.slots import ArmPolicy
from pipeline.data.schema import Source
from pipeline.guard import finite
from pipeline.teleop.mapping import MappingLimits, RelativeMotionMapping
from pipeline.teleop.noise import CommandNoise
from pipeline.teleop.messages import OperatorInput, OperatorView, VRSample

TAKEOVER, HANDBACK = "takeover", "handback"
EVENTS = (TAKEOVER, HANDBACK)


@dataclass(frozen=True)
class ArmTick:
    """What the arm slot did in one 30 Hz tick."""

    commands: np.ndarray  # (k, 6) rad joint targets, applied evenly across the tick
    source: Source  # who produced them
    intervention: bool = False  # the operator has taken over from a policy
    release: bool = False  # the operator pressed release during the tick (the copilot opens the hand)
    hand: np.ndarray | None = None  # the operator's latest retargeted hand joints (full teleoperation)
    stale: int = 0  # input sub-ticks without a fresh sample (the arm held)
    event: str | None = None  # TAKEOVER or HANDBACK when control changed hands at this tick
    target: np.ndarray | None = None  # (7,) the hand pose the tick's last command drives toward: where the arm is sent by the tick's end (None: joint-space commands)
    perturbation: np.ndarray | None = None  # (6,) DART offset the executed target had on top of `target` (None: none)


class ArmSlot(Protocol):
    done: bool  # the session is over (the operator finished, a replayed log ended)
    anchors: int  # how many times the operator's mapping (re-)anchored
    rejected: int  # inputs the finite-value guard replaced (operator samples, policy actions)

    def tick(self, obs: Mapping[str, np.ndarray], view: OperatorView, recorder: Any = None) -> ArmTick: ...


class OperatorArm:
    """The operator drives the arm: each input sample -> relative motion mapping -> QP IK.

    realtime: pace the reads to the wall clock (a live operator); a simulated or replayed input is
    read as fast as the simulation runs.
    """

    def __init__(
        self, operator: OperatorInput, ik: ArmIK, limits: MappingLimits, q0: np.ndarray, control_hz: float,
        realtime: bool = False, noise: CommandNoise | None = None,
    ) -> None:  # fmt: skip
        self.operator, self.ik = operator, ik
        self.noise = noise  # DART: executed targets are perturbed, the recorded (mapped) ones are not
        self.rate_hz = operator.rate_hz
        self.mapping = RelativeMotionMapping(limits, 1.0 / self.rate_hz)
        self.q = np.asarray(q0, dtype=float).copy()
        self.sub = max(1, int(round(self.rate_hz / control_hz)))  # input samples per tick
        self.realtime = realtime
        self.rejected = 0  # samples with NaN / Inf that were dropped (the arm held, as for a stale stream)
        self._wall0: float | None = None

    @property
    def done(self) -> bool:
        return bool(getattr(self.operator, "done", False))

    @property
    def anchors(self) -> int:
        return self.mapping.anchors

    def read(self, view: OperatorView, recorder: Any = None) -> list[tuple[float, VRSample | None]]:
        """This tick's input samples, (session time, sample or None where the stream was stale)."""
        if self._wall0 is None:
            self._wall0 = time.perf_counter() - view.t
        out = []
        for j in range(self.sub):
            ts = view.t + j / self.rate_hz
            if self.realtime:
                time.sleep(max(0.0, self._wall0 + ts - time.perf_counter()))
            sample = self.operator.read(dataclasses.replace(view, t=ts))
            if sample is not None and not (finite(sample.pose, (7,)) and (sample.hand is None or finite(sample.hand))):
                self.rejected += 1  # the finite-value contract: a bad sample never reaches the mapping or the IK
                sample = None
            if recorder is not None:
                recorder.vr_sample(ts, sample)
            out.append((ts, sample))
        return out

    def command(self, sample: VRSample | None, ee_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """One sample -> (6,) joint command and the (7,) mapped target pose (None until the first engage).
        A missing sample (a stale stream) releases the clutch: the target holds, so the arm holds."""
        if sample is None:
            target = self.mapping.update(None, False, ee_pose)
        else:
            target = self.mapping.update(sample.pose, sample.buttons.engage, ee_pose)
        if target is not None:
            executed = target if self.noise is None else self.noise(target, self.mapping.engaged)
            self.q = self.ik.solve(self.q, executed)
        return self.q.copy(), target

    def drive(self, samples: list[tuple[float, VRSample | None]], ee_pose: np.ndarray, recorder: Any = None) -> ArmTick:
        """The tick's commands from its samples."""
        commands, release, hand, targets = [], False, None, []
        for ts, sample in samples:
            q, target = self.command(sample, ee_pose)
            commands.append(q)
            targets.append(target)
            if sample is not None:
                release |= sample.buttons.release
                hand = sample.hand if sample.hand is not None else hand
            if recorder is not None:
                recorder.arm_command(ts, q, target, self.mapping.engaged)
        stale = sum(s is None for _, s in samples)
        offset = None if self.noise is None or targets[-1] is None else self.noise.offset.copy()
        return ArmTick(np.stack(commands), Source.OPERATOR, release=release, hand=hand, stale=stale, target=targets[-1] if targets else None,
                       perturbation=offset)  # fmt: skip

    def take_over(self, q_arm: np.ndarray) -> None:
        """Start driving from the arm's current target (someone else moved it): the next engage
        anchors the mapping at the robot's pose then."""
        self.q = np.asarray(q_arm, dtype=float).copy()
        self.mapping.reset()

    def tick(self, obs: Mapping[str, np.ndarray], view: OperatorView, recorder: Any = None) -> ArmTick:
        return self.drive(self.read(view, recorder), view.ee_pose, recorder)


class PolicyArm:
    """An ArmPolicy drives the arm, one command (or a (k, 6) stream) per tick."""

    anchors = 0

    def __init__(self, policy: ArmPolicy, control_hz: float) -> None:
        self.policy, self.control_hz = policy, control_hz
        self.done = False
        policy.reset()

    @property
    def rejected(self) -> int:
        return int(getattr(self.policy, "rejected", 0))

    def tick(self, obs: Mapping[str, np.ndarray], view: OperatorView, recorder: Any = None) -> ArmTick:
        commands = np.atleast_2d(np.asarray(self.policy.act(obs), dtype=float))
        target = getattr(self.policy, "target", None)  # an end-effector policy's hand pose target (action_space.SpaceArmPolicy)
        if recorder is not None:
            for j, q in enumerate(commands):
                recorder.arm_command(view.t + j / (self.control_hz * len(commands)), q, target, False)
        return ArmTick(commands, Source.POLICY, target=None if target is None else np.asarray(target, dtype=float).copy())


class TakeoverArm:
    """A policy drives the arm; the operator watching may take over (engage) and hand back (handback).

    The operator's input is read every tick either way (and recorded), so a takeover acts within the
    tick the operator pressed engage, from where the policy left the arm.
    """

    def __init__(self, policy: PolicyArm, operator: OperatorArm) -> None:
        self.policy, self.operator = policy, operator
        self.operating = False  # the operator has the arm

    @property
    def done(self) -> bool:
        return self.operator.done

    @property
    def anchors(self) -> int:
        return self.operator.anchors

    @property
    def rejected(self) -> int:
        return self.policy.rejected + self.operator.rejected

    def tick(self, obs: Mapping[str, np.ndarray], view: OperatorView, recorder: Any = None) -> ArmTick:
        samples = self.operator.read(view, recorder)
        fresh = [s for _, s in samples if s is not None]
        event = None
        if not self.operating and any(s.buttons.engage for s in fresh):
            self.operator.take_over(obs["arm_target"])
            self.operating, event = True, TAKEOVER
        elif self.operating and any(s.buttons.handback for s in fresh):
            self.operator.mapping.release()
            self.operating, event = False, HANDBACK
        if self.operating:
            return dataclasses.replace(self.operator.drive(samples, view.ee_pose, recorder), intervention=True, event=event)
        stale = sum(s is None for _, s in samples)
        return dataclasses.replace(self.policy.tick(obs, view, recorder), stale=stale, event=event)

"""The hand slot of the teleop loop: who drives the fingers while the arm slot drives the arm.

- `HandCopilot` (shared autonomy): any HandPolicy (pipeline/control/slots.py: the force-adaptive
  controller, the LSTM, DexGrasp-VLA) drives the fingers as the operator's copilot. It keeps the
  hand open until a grasp trigger fires, runs the policy every tick while grasping, and opens the
  hand when the operator presses release (then re-arms once the hand has moved away from the
  object, so a failed grasp can be retried). Frames are labelled `Source.COPILOT`.
- `OperatorHand` (full teleoperation): the fingers follow the operator's retargeted hand tracking
  carried by the VR samples. Frames are labelled `Source.TELEOP`.

The default `ProximityTrigger` fires when the object sits between the open fingers and the hand has
been still for a moment. It reads the object's pose from the simulator: privileged state standing
in for the perception a vision-free controller lacks. A policy that sees (DexGrasp-VLA) decides for
itself: give it `PolicyTrigger`, which lets it act from the first tick and, after the operator's
release, holds the hand open until the hand has moved away from where it let go (proprioception only),
so the policy never closes again on the object it just placed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pipeline.control.grasp_planner import finger_roots_z
from pipeline.control.slots import HandPolicy
from pipeline.data.schema import Source
from pipeline.sim.env import object_in_hand
from pipeline.sim.hands.spec import HandSpec
from pipeline.teleop.arm_slot import ArmTick

REARM_M = 0.05  # PolicyTrigger: how far the hand moves from where it let go before the policy acts again
STILL_SPEED_M_S = 0.03  # the hand counts as still below this speed ...
STILL_S = 0.2  # ... for this long
OPEN_TOLERANCE_RAD = 0.12  # every joint this close to the open pose: the hand is open


@dataclass(frozen=True)
class GraspBox:
    """Where the object's centre must be in the hand base frame for a grasp (m): between the open
    fingers (x lateral, y palmar, z along the fingers)."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]

    def contains(self, p: np.ndarray) -> bool:
        return bool(self.x[0] <= p[0] <= self.x[1] and self.y[0] <= p[1] <= self.y[1] and self.z[0] <= p[2] <= self.z[1])


def grasp_box(hand: HandSpec) -> GraspBox:
    """The region under the palm and inside the finger roots where the top-down pre-grasp puts objects."""
    roots = finger_roots_z(hand)
    palm = hand.palm_half_size
    return GraspBox(x=(-palm[0] * 0.8, palm[0] * 0.8), y=(palm[1], palm[1] + 0.09), z=(roots - 0.10, roots + 0.02))


class ProximityTrigger:
    """Fires once the object is inside the grasp box and the hand has been still for STILL_S."""

    def __init__(self, hand: HandSpec, dt: float) -> None:
        self.box, self.dt = grasp_box(hand), dt
        self.reset()

    def reset(self) -> None:
        self._still_s = 0.0
        self._last: np.ndarray | None = None

    def in_reach(self, obs: dict) -> bool:
        return self.box.contains(object_in_hand(obs))

    def __call__(self, obs: dict) -> bool:
        pos = obs["ee_pose"][:3].astype(float)
        speed = 0.0 if self._last is None else float(np.linalg.norm(pos - self._last)) / self.dt
        self._last = pos
        self._still_s = self._still_s + self.dt if speed < STILL_SPEED_M_S else 0.0
        return self._still_s >= STILL_S and self.in_reach(obs)


    def on_release(self, obs: Mapping[str, np.ndarray]) -> None: ...


class PolicyTrigger:
    """For policies that decide the grasp themselves: the policy runs from the first tick; after a
    release it waits until the hand base is `rearm_m` from where it was when the operator let go."""

    def __init__(self, rearm_m: float = REARM_M) -> None:
        self.rearm_m = rearm_m
        self.reset()

    def reset(self) -> None:
        self._released_at: np.ndarray | None = None

    def on_release(self, obs: Mapping[str, np.ndarray]) -> None:
        self._released_at = np.asarray(obs["ee_pose"][:3], dtype=float).copy()

    def in_reach(self, obs: Mapping[str, np.ndarray]) -> bool:
        at = self._released_at
        return at is not None and float(np.linalg.norm(np.asarray(obs["ee_pose"][:3], dtype=float) - at)) < self.rearm_m

    def __call__(self, obs: Mapping[str, np.ndarray]) -> bool:
        return not self.in_reach(obs)


class HandSlot(Protocol):
    """One hand command per 30 Hz tick, given the observation and what the arm slot did this tick."""

    source: Source
    rejected: int  # actions the finite-value guard replaced

    def act(self, obs: Mapping[str, np.ndarray], arm: ArmTick) -> np.ndarray: ...


class HandCopilot:
    """States: `open` (waiting for the trigger) -> `grasping` (the policy acts) -> `releasing`
    (after the operator's release: open pose until the object is out of reach) -> `open`."""

    source = Source.COPILOT

    def __init__(self, hand: HandSpec, policy: HandPolicy, trigger: ProximityTrigger | PolicyTrigger) -> None:
        self.hand, self.policy, self.trigger = hand, policy, trigger
        self.name = policy.name
        self.open_pose = hand.open_targets()
        self.reset()

    @property
    def rejected(self) -> int:
        return int(getattr(self.policy, "rejected", 0))

    def reset(self) -> None:
        self.state = "open"
        self.grasps = 0
        self.trigger.reset()

    def act(self, obs: Mapping[str, np.ndarray], arm: ArmTick) -> np.ndarray:
        """(n_act,) hand joint targets for this tick; `arm.release`: the operator pressed release."""
        release = arm.release
        if release and self.state == "grasping":
            self.state = "releasing"
            self.trigger.on_release(obs)
        if self.state == "releasing" and not release and not self.trigger.in_reach(obs):
            self.state = "open"
            self.trigger.reset()
        if self.state == "open" and not release and self.trigger(obs):
            self.state = "grasping"
            self.grasps += 1
            self.policy.reset()
        if self.state == "grasping":
            return np.asarray(self.policy.act(obs), dtype=float)
        return self.open_pose.copy()


class OperatorHand:
    """Full teleoperation: the fingers follow the `hand` joints of the operator's latest VR sample,
    holding the last command while none arrives (and the initial targets before the first)."""

    source = Source.TELEOP
    rejected = 0  # the operator's samples are guarded in the arm slot, with the pose they came with

    def __init__(self) -> None:
        self.command: np.ndarray | None = None

    def act(self, obs: Mapping[str, np.ndarray], arm: ArmTick) -> np.ndarray:
        if arm.hand is not None:
            self.command = np.asarray(arm.hand, dtype=float)
        elif self.command is None:
            self.command = np.asarray(obs["hand_target"], dtype=float)
        return self.command


def hand_is_open(hand_qpos: np.ndarray, open_pose: np.ndarray) -> bool:
    return bool(np.abs(np.asarray(hand_qpos, dtype=float) - open_pose).max() < OPEN_TOLERANCE_RAD)

"""Task success signals computed from the simulation state: grasped, lifted, held, placed."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from pipeline.sim.contacts import touching_bodies

LIFT_HEIGHT_M = 0.05  # above the object's start height
HOLD_DURATION_S = 2.0
AT_REST_SPEED = 0.02  # m/s
MIN_HAND_CONTACTS = 2  # distinct hand bodies (palm, phalanges) touching the object, thumb included


@dataclass
class SuccessSignals:
    grasped: bool = False  # thumb and another hand part touch the object
    lifted: bool = False  # object higher than its start by LIFT_HEIGHT_M
    held: bool = False  # grasped and lifted for HOLD_DURATION_S in a row (latched)
    placed: bool = False  # at rest inside the target region, hand let go
    held_time_s: float = 0.0
    lift_m: float = 0.0
    ever_lifted: bool = False

    def as_dict(self) -> dict[str, float | bool]:
        return dict(
            grasped=self.grasped, lifted=self.lifted, held=self.held, placed=self.placed,
            held_time_s=self.held_time_s, lift_m=self.lift_m,
        )  # fmt: skip


@dataclass
class SuccessTracker:
    """Updates SuccessSignals once per control tick for one target object."""

    model: mujoco.MjModel
    object_body: int
    hand_bodies: set[int]
    thumb_bodies: set[int]
    start_z: float
    dt: float
    target_region: tuple[float, float, float] | None = None
    signals: SuccessSignals = field(default_factory=SuccessSignals)

    def update(self, data: mujoco.MjData) -> SuccessSignals:
        touching = touching_bodies(self.model, data, self.object_body)
        return advance(
            self.signals, bool(touching & self.thumb_bodies), len(touching & self.hand_bodies), data.xpos[self.object_body],
            lambda: float(np.linalg.norm(data.cvel[self.object_body][3:])), self.start_z, self.dt, self.target_region,
        )  # fmt: skip


def advance(
    s: SuccessSignals, thumb_touches: bool, hand_contacts: int, pos: Any, speed: Callable[[], float], start_z: float,
    dt: float, target_region: tuple[float, float, float] | None,
) -> SuccessSignals:  # fmt: skip
    """One tick of the success signals from what the simulator says (any simulator): whether the thumb
    touches the target, how many hand bodies do, the target's position and (read only when a target
    region is set) its speed."""
    s.grasped = thumb_touches and hand_contacts >= MIN_HAND_CONTACTS
    s.lift_m = float(pos[2]) - start_z
    s.lifted = s.lift_m >= LIFT_HEIGHT_M
    s.ever_lifted |= s.lifted
    s.held_time_s = s.held_time_s + dt if (s.grasped and s.lifted) else 0.0
    s.held |= s.held_time_s >= HOLD_DURATION_S
    if target_region is not None:
        x, y, h = target_region
        inside = abs(pos[0] - x) <= h and abs(pos[1] - y) <= h
        s.placed = bool(inside and not hand_contacts and speed() < AT_REST_SPEED and s.ever_lifted and s.lift_m < 0.02)
    return s

"""What an operator input sends: one VR controller sample (pose, buttons, optional hand tracking).

Every input behind `OperatorInput` (the simulated VR operator, the live network endpoint, replay
of a recorded session) yields these, so the teleop loop never knows which one drives it.

Frames and units: `pose` is the controller pose in the VR device's own frame, [x, y, z] in metres
and a unit quaternion [qw, qx, qy, qz] (MuJoCo's order). The relative motion mapping
(pipeline/teleop/mapping.py) makes the VR frame's origin and axes irrelevant. `t` is the sender's
clock in seconds; `seq` increases by at least one per sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

VR_RATE_HZ = 90.0  # the paper's OpenXR stream rate
HAND_STILL_RAD_S = 0.05  # finger joints slower than this: an operator sees the hand has closed


@dataclass(frozen=True)
class Buttons:
    engage: bool = False  # clutch held: the arm follows the controller (re-anchors on every press)
    release: bool = False  # let go of the object: the hand opens
    handback: bool = False  # after taking over from a policy: give the arm back to it


@dataclass(frozen=True)
class VRSample:
    t: float  # s, sender clock
    seq: int
    pose: np.ndarray  # (7,) [x, y, z, qw, qx, qy, qz] controller pose in the VR frame
    buttons: Buttons = field(default_factory=Buttons)
    hand: np.ndarray | None = None  # (n_hand,) retargeted finger joint targets, rad (full teleoperation only)


@dataclass(frozen=True)
class OperatorView:
    """What a (simulated) operator sees of the scene at a tick: the robot hand, the object, the goal."""

    t: float  # s, session time
    ee_pose: np.ndarray  # (7,) robot hand base pose in the world
    object_pose: np.ndarray  # (7,) target object pose in the world
    target_region: tuple[float, float, float] | None  # x, y, half size of the place region, m
    hand_closed: bool  # the fingers have closed and stopped moving
    hand_open: bool  # the fingers are back at the open pose


class OperatorInput(Protocol):
    """A source of VR samples at `rate_hz`: `read(view)` returns this sub-tick's sample, or None when
    no fresh sample is available (a stale live stream), in which case the loop holds the arm."""

    rate_hz: float

    def read(self, view: OperatorView) -> VRSample | None: ...

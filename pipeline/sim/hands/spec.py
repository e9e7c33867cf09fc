"""The data a hand constants module fills in; the builder in pipeline/sim/hand.py reads only this."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointSpec:
    """One hinge at the proximal end of a segment; `axis` in the finger's local frame."""

    name: str
    axis: tuple[float, float, float]
    range: tuple[float, float]  # rad


@dataclass(frozen=True)
class SegmentSpec:
    """One phalanx: a capsule of `length` along the finger's local +z, hinged at its base."""

    joints: tuple[JointSpec, ...]
    length: float  # m, between joint and the next joint (or the tip's dome centre)
    radius: float  # m


@dataclass(frozen=True)
class FingerSpec:
    """A finger: base pose on the palm (hand frame) and its chain of segments.

    Finger local frame: +z along the finger, +y the palmar side (flexion curls toward +y), so
    flexion hinges use axis (-1, 0, 0). The last segment is the fingertip and carries the taxels.
    """

    name: str
    base_pos: tuple[float, float, float]
    base_quat: tuple[float, float, float, float]
    segments: tuple[SegmentSpec, ...]


@dataclass(frozen=True)
class ActuatorSpec:
    """A position servo on one joint; `kp` in N m / rad, `max_torque` its effort limit in N m."""

    name: str
    joint: str
    kp: float
    max_torque: float = 1.0


@dataclass(frozen=True)
class CouplingSpec:
    """joint `follower` = ratio * joint `leader` (a linkage, as in under-actuated hands)."""

    follower: str
    leader: str
    ratio: float


@dataclass(frozen=True)
class TactilePadSpec:
    """Taxel grid on the fingertip capsule's palmar side: rows run proximal -> distal (over the
    cylinder then onto the dome), columns run across the pad."""

    rows: int = 10
    cols: int = 12
    arc: float = 2.6  # rad covered across the pad, centred on the palmar side (+y)
    start: float = 0.004  # m from the segment base where the first row sits
    dome_angle: float = 1.1  # rad of the tip's dome covered by the last rows


@dataclass(frozen=True)
class HandSpec:
    """Everything that differs between hand models."""

    name: str
    palm_half_size: tuple[float, float, float]  # box half extents in the hand frame, m
    palm_pos: tuple[float, float, float]
    palm_mass: float  # kg
    segment_mass: float  # kg per phalanx
    fingers: tuple[FingerSpec, ...]
    actuators: tuple[ActuatorSpec, ...]
    couplings: tuple[CouplingSpec, ...]
    pad: TactilePadSpec
    joint_damping: float
    joint_armature: float
    closed_pose: dict[str, float]  # a power-grasp closure target per actuator (rad), past contact
    open_pose: dict[str, float]  # pre-grasp opening per actuator (rad)

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actuators)

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fingers)

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)

    def open_targets(self) -> np.ndarray:
        """(n_act,) the open pose as actuator targets, in actuator order (rad)."""
        return np.array([self.open_pose[a.name] for a in self.actuators])

    def closed_targets(self) -> np.ndarray:
        """(n_act,) the closed power-grasp pose as actuator targets, in actuator order (rad)."""
        return np.array([self.closed_pose[a.name] for a in self.actuators])

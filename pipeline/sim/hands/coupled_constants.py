"""A second hand with other kinematics (the paper's RY-H2 role): 6 actuated DoF, coupled joints.

Each long finger has one servo on its MCP joint that drives the PIP joint through a linkage
(PIP = 1.1 * MCP); the thumb has a rotation servo and one flexion servo driving both of its
flexion joints. Wider palm, thicker, shorter fingers, no index abduction.
"""

from __future__ import annotations

from pipeline.sim.hands.spec import (
    ActuatorSpec,
    CouplingSpec,
    FingerSpec,
    HandSpec,
    JointSpec,
    SegmentSpec,
    TactilePadSpec,
)
from pipeline.sim.hands.xhand_constants import FLEX, IDENTITY, THUMB_QUAT, THUMB_ROT_AXIS

RADIUS = 0.0105
PIP_RATIO = 1.1


def _finger(name: str, x: float, lengths: tuple[float, float]) -> FingerSpec:
    return FingerSpec(
        name=name,
        base_pos=(x, 0.002, 0.100),
        base_quat=IDENTITY,
        segments=(
            SegmentSpec((JointSpec(f"{name}_mcp", FLEX, (0.0, 1.5)),), lengths[0], RADIUS),
            SegmentSpec((JointSpec(f"{name}_pip", FLEX, (0.0, 1.65)),), lengths[1], RADIUS),
        ),
    )


FINGERS = (
    FingerSpec(
        name="thumb",
        base_pos=(0.034, 0.015, 0.024),
        base_quat=THUMB_QUAT,
        segments=(
            SegmentSpec(
                (JointSpec("thumb_rot", THUMB_ROT_AXIS, (0.0, 1.7)), JointSpec("thumb_mcp", FLEX, (0.0, 1.0))),
                0.046,
                RADIUS,
            ),
            SegmentSpec((JointSpec("thumb_ip", FLEX, (0.0, 1.3)),), 0.028, RADIUS),
        ),
    ),
    _finger("index", 0.032, (0.042, 0.028)),
    _finger("middle", 0.0107, (0.046, 0.030)),
    _finger("ring", -0.0107, (0.042, 0.028)),
    _finger("little", -0.032, (0.036, 0.025)),
)

ACTUATORS = (
    ActuatorSpec("thumb_rot", "thumb_rot", 3.0),
    ActuatorSpec("thumb_flex", "thumb_mcp", 3.0),
    ActuatorSpec("index", "index_mcp", 1.6),
    ActuatorSpec("middle", "middle_mcp", 1.6),
    ActuatorSpec("ring", "ring_mcp", 1.6),
    ActuatorSpec("little", "little_mcp", 1.6),
)
COUPLINGS = (
    CouplingSpec("thumb_ip", "thumb_mcp", 1.2),
    *(CouplingSpec(f"{f}_pip", f"{f}_mcp", PIP_RATIO) for f in ("index", "middle", "ring", "little")),
)

COUPLED6 = HandSpec(
    name="coupled6",
    palm_half_size=(0.05, 0.013, 0.051),
    palm_pos=(0.0, 0.0, 0.051),
    palm_mass=0.5,
    segment_mass=0.03,
    fingers=FINGERS,
    actuators=ACTUATORS,
    couplings=COUPLINGS,
    pad=TactilePadSpec(),
    joint_damping=0.08,
    joint_armature=8e-4,
    closed_pose={"thumb_rot": 1.6, "thumb_flex": 1.0, "index": 1.5, "middle": 1.5, "ring": 1.5, "little": 1.5},
    open_pose={"thumb_rot": 1.45, "thumb_flex": 0.0, "index": 0.0, "middle": 0.0, "ring": 0.0, "little": 0.0},
)

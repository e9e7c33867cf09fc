"""Xhand-like right hand: 12 actuated DoF (thumb 3, index 3 with abduction, middle/ring/little 2)."""

from __future__ import annotations

import numpy as np

from pipeline.sim.hands.spec import (
    ActuatorSpec,
    FingerSpec,
    HandSpec,
    JointSpec,
    SegmentSpec,
    TactilePadSpec,
)

# Hand frame: +z from the wrist toward the fingertips, +y out of the palm (palmar), +x toward the
# thumb. The palm spans z in [0, 0.10].
FLEX = (-1.0, 0.0, 0.0)
ABDUCT = (0.0, 1.0, 0.0)
IDENTITY = (1.0, 0.0, 0.0, 0.0)
RADIUS = 0.0095

# The thumb leaves the palm at elevation THUMB_ELEVATION in the palm plane; its opposition hinge
# turns it about the hand's z axis until its pad faces the fingers across the palm.
THUMB_ELEVATION = np.radians(35.0)
_e = THUMB_ELEVATION
# Thumb local frame in hand coordinates: x_t = +y_hand, y_t (pad) = (-sin e, 0, cos e), z_t = (cos e, 0, sin e).
_R = np.array([[0.0, -np.sin(_e), np.cos(_e)], [1.0, 0.0, 0.0], [0.0, np.cos(_e), np.sin(_e)]])
_q = np.zeros(4)
__import__("mujoco").mju_mat2Quat(_q, _R.reshape(9))
THUMB_QUAT = tuple(float(v) for v in _q)
THUMB_ROT_AXIS = (0.0, float(np.cos(_e)), float(np.sin(_e)))  # hand z in the thumb frame


def _finger(name: str, x: float, lengths: tuple[float, float], abduction: bool = False) -> FingerSpec:
    base_joints = (JointSpec(f"{name}_abd", ABDUCT, (-0.2, 0.2)),) if abduction else ()
    return FingerSpec(
        name=name,
        base_pos=(x, 0.002, 0.098),
        base_quat=IDENTITY,
        segments=(
            SegmentSpec(base_joints + (JointSpec(f"{name}_mcp", FLEX, (0.0, 1.6)),), lengths[0], RADIUS),
            SegmentSpec((JointSpec(f"{name}_pip", FLEX, (0.0, 1.75)),), lengths[1], RADIUS),
        ),
    )


FINGERS = (
    FingerSpec(
        name="thumb",
        base_pos=(0.008, 0.016, 0.004),
        base_quat=THUMB_QUAT,
        segments=(
            SegmentSpec(
                (JointSpec("thumb_rot", THUMB_ROT_AXIS, (0.0, 1.7)), JointSpec("thumb_mcp", FLEX, (-1.2, 1.2))),
                0.040,
                RADIUS,
            ),
            SegmentSpec((JointSpec("thumb_ip", FLEX, (0.0, 1.5)),), 0.028, RADIUS),
        ),
    ),
    _finger("index", 0.0285, (0.046, 0.030), abduction=True),
    _finger("middle", 0.0095, (0.050, 0.032)),
    _finger("ring", -0.0095, (0.046, 0.030)),
    _finger("little", -0.0285, (0.040, 0.027)),
)

JOINT_ORDER = (
    "thumb_rot", "thumb_mcp", "thumb_ip",
    "index_abd", "index_mcp", "index_pip",
    "middle_mcp", "middle_pip",
    "ring_mcp", "ring_pip",
    "little_mcp", "little_pip",
)  # fmt: skip

FINGER_MAX_TORQUE = 1.2
KP = {"thumb_rot": 3.0, "thumb_mcp": 2.5, "thumb_ip": 1.5, "index_abd": 1.0}
# Effort limits (N m): fingertip forces of ~10-20 N at these lever arms, as on a real Xhand-class hand.
MAX_TORQUE = {"thumb_rot": 2.5, "thumb_mcp": 2.5, "thumb_ip": 1.5}
ACTUATORS = tuple(ActuatorSpec(j, j, KP.get(j, 1.0), MAX_TORQUE.get(j, FINGER_MAX_TORQUE)) for j in JOINT_ORDER)

OPEN_POSE = {j: 0.0 for j in JOINT_ORDER} | {"thumb_rot": 1.57, "thumb_mcp": -1.1, "thumb_ip": 1.0}
CLOSED_POSE = {j: 0.0 for j in JOINT_ORDER} | {
    "thumb_rot": 1.57, "thumb_mcp": 0.6, "thumb_ip": 1.2,
    "index_mcp": 1.6, "index_pip": 1.75, "middle_mcp": 1.6, "middle_pip": 1.75,
    "ring_mcp": 1.6, "ring_pip": 1.75, "little_mcp": 1.6, "little_pip": 1.75,
}  # fmt: skip

XHAND = HandSpec(
    name="xhand",
    palm_half_size=(0.045, 0.012, 0.05),
    palm_pos=(0.0, 0.0, 0.05),
    palm_mass=0.45,
    segment_mass=0.025,
    fingers=FINGERS,
    actuators=ACTUATORS,
    couplings=(),
    pad=TactilePadSpec(),
    joint_damping=0.05,
    joint_armature=5e-4,
    closed_pose=CLOSED_POSE,
    open_pose=OPEN_POSE,
)

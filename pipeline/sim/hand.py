"""Builds any hand described by a HandSpec (pipeline/sim/hands) into an MjSpec body tree."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.errors import UnknownNameError
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.physics import HAND_CONTACT

PREFIX = "hand/"
BASE_BODY = PREFIX + "base"
PALM_GEOM = PREFIX + "palm"
WRIST_CAMERA = "wrist"
# The wrist camera: a RealSense D405 (87 x 58 deg; the 4:3 image is its 58 deg-high centre crop) on a
# bracket at the wrist, looking along the palm at the space between the thumb and the fingers where a
# top-down pre-grasp puts the object (grasp_planner.top_down_pregrasp: 4-8 cm under the palm face,
# 4.5-8 cm from the wrist). Hand frame (hands/xhand_constants.py): +x thumb, +y palmar, +z fingers.
# Its axis meets the palm normal through the grasp region 8.5 cm under the palm face, a little past
# the object at the pre-grasp, so the object is nearest the image centre over the last centimetres
# of an approach and stays in view from farther away. Checked by tests/sim/test_wrist_camera.py;
# docs/sim.md ("The wrist camera") has the numbers.
WRIST_CAMERA_FOVY_DEG = 58.0
WRIST_CAMERA_EYE = (0.01, 0.005, 0.065)  # m outside the palm's little-finger edge, below its palmar face, behind the wrist
WRIST_CAMERA_AIM = (0.085, 0.065)  # m below the palmar face, from the wrist along the fingers (on the hand's mid-plane)


def hand_spec(name: str) -> HandSpec:
    """The constants of the hand model `name`."""
    from pipeline.sim.hands import HANDS

    if name not in HANDS:
        raise UnknownNameError("hand", name, sorted(HANDS))
    return HANDS[name]


@dataclass(frozen=True)
class HandNames:
    """MuJoCo names of a built hand, in the hand spec's finger/actuator order."""

    tip_bodies: tuple[str, ...]
    tip_geoms: tuple[str, ...]
    joints: tuple[str, ...]  # the actuated joints, in actuator order
    actuators: tuple[str, ...]
    geoms: tuple[str, ...]  # every collision geom of the hand (palm + phalanges)


def names(hand: HandSpec) -> HandNames:
    tips = tuple(f"{PREFIX}{f.name}_tip" for f in hand.fingers)
    geoms = [PALM_GEOM]
    for f in hand.fingers:
        geoms += [f"{PREFIX}{f.name}_seg{i}" for i in range(len(f.segments))]
    return HandNames(
        tip_bodies=tips,
        tip_geoms=tuple(f"{PREFIX}{f.name}_seg{len(f.segments) - 1}" for f in hand.fingers),
        joints=tuple(PREFIX + a.joint for a in hand.actuators),
        actuators=tuple(PREFIX + a.name for a in hand.actuators),
        geoms=tuple(geoms),
    )


def add_hand(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    hand: HandSpec,
    pos: Sequence[float] = (0.0, 0.0, 0.0),
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    gravcomp: bool = True,
) -> mujoco.MjsBody:
    """Add the hand under `parent`; its base (wrist) frame at `pos`/`quat` in the parent frame."""
    base = parent.add_body(name=BASE_BODY, pos=list(pos), quat=list(quat))
    base.gravcomp = 1.0 if gravcomp else 0.0
    base.add_geom(
        name=PALM_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(hand.palm_half_size),
        pos=list(hand.palm_pos),
        mass=hand.palm_mass,
        rgba=[0.2, 0.2, 0.22, 1],
        **HAND_CONTACT,
    )
    eye, quat = wrist_camera_pose(hand)
    base.add_camera(name=WRIST_CAMERA, pos=list(eye), quat=list(quat), fovy=WRIST_CAMERA_FOVY_DEG)
    for finger in hand.fingers:
        body = base
        for i, seg in enumerate(finger.segments):
            last = i == len(finger.segments) - 1
            if i == 0:
                bpos, bquat = list(finger.base_pos), list(finger.base_quat)
            else:
                bpos, bquat = [0.0, 0.0, finger.segments[i - 1].length], [1.0, 0.0, 0.0, 0.0]
            name = f"{PREFIX}{finger.name}_tip" if last else f"{PREFIX}{finger.name}_link{i}"
            body = body.add_body(name=name, pos=bpos, quat=bquat)
            body.gravcomp = 1.0 if gravcomp else 0.0
            for js in seg.joints:
                body.add_joint(
                    name=PREFIX + js.name,
                    type=mujoco.mjtJoint.mjJNT_HINGE,
                    axis=list(js.axis),
                    range=list(js.range),
                    limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                    damping=hand.joint_damping,
                    armature=hand.joint_armature,
                )
            body.add_geom(
                name=f"{PREFIX}{finger.name}_seg{i}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, 0, 0, seg.length],
                size=[seg.radius, 0, 0],
                mass=hand.segment_mass,
                rgba=[0.85, 0.75, 0.55, 1] if last else [0.3, 0.3, 0.33, 1],
                **HAND_CONTACT,
            )
    for act in hand.actuators:
        a = spec.add_actuator(name=PREFIX + act.name, target=PREFIX + act.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=act.kp, kv=0.0)
        a.forcerange = [-act.max_torque, act.max_torque]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint = joint_range(hand, act.joint)
        a.ctrlrange = list(joint)
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for c in hand.couplings:
        eq = spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT, name1=PREFIX + c.follower, name2=PREFIX + c.leader
        )
        eq.data[:5] = [0.0, c.ratio, 0.0, 0.0, 0.0]
        eq.solref = [0.005, 1.0]
    return base


def joint_range(hand: HandSpec, joint: str) -> tuple[float, float]:
    """(low, high) rad of a hand joint by its spec name (no 'hand/' prefix)."""
    for f in hand.fingers:
        for s in f.segments:
            for j in s.joints:
                if j.name == joint:
                    return j.range
    raise UnknownNameError("hand joint", joint, [j.name for f in hand.fingers for s in f.segments for j in s.joints])


def wrist_camera_pose(hand: HandSpec) -> tuple[np.ndarray, np.ndarray]:
    """(eye (3,) m, quat (4,)) of the wrist camera in the hand base frame (see WRIST_CAMERA_*).

    The camera looks at the aim point; its image's long axis lies in the plane through the eye and
    the palm normal at the aim point, so an approach along the palm normal moves the object along
    the wider field of view (73 deg) rather than the narrower (58 deg).
    """
    hx, hy, _ = hand.palm_half_size
    out, below, back = WRIST_CAMERA_EYE
    eye = np.array([-hx - out, hy + below, -back])
    aim = np.array([0.0, hy + WRIST_CAMERA_AIM[0], WRIST_CAMERA_AIM[1]])
    up = np.cross(aim - eye, (0.0, 1.0, 0.0))  # image up: normal to that plane, toward the little finger
    return eye, look_at_quat(eye, aim, up)


def look_at_quat(eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0, 0, 1)) -> np.ndarray:
    """Quaternion of a MuJoCo camera frame (looks along -z, +y up) at `eye` looking at `target`."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross([0.0, 1.0, 0.0], back)
    right /= np.linalg.norm(right)
    cam_up = np.cross(back, right)
    R = np.stack([right, cam_up, back], axis=1)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(9))
    return q

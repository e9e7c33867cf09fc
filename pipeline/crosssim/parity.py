"""Kinematic parity: the frames of the flange, the hand base and every fingertip for one joint
configuration, posed in MuJoCo and in PyBullet (no dynamics: joints set, forward kinematics read)."""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from pipeline.crosssim.world import build_world
from pipeline.errors import UnknownNameError
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import BASE_BODY, PREFIX, hand_spec
from pipeline.sim.hand import names as hand_names
from pipeline.sim.world import MODES, WorldLayout, build_spec

Frames = dict[str, tuple[np.ndarray, np.ndarray]]  # frame name -> (pos (3,) m, quat (4,) w-x-y-z)


def frame_names(mode: str, hand: str) -> tuple[str, ...]:
    tips = hand_names(hand_spec(hand)).tip_bodies
    return ((UR.FLANGE_SITE,) if mode == "arm" else ()) + (BASE_BODY, *tips)


def random_configuration(hand: str, rng: np.random.Generator, mode: str) -> dict[str, float]:
    """Every hand joint uniform in its range (couplings honoured), and the arm's six in +-pi."""
    spec = hand_spec(hand)
    q = {PREFIX + j.name: float(rng.uniform(*j.range)) for f in spec.fingers for s in f.segments for j in s.joints}
    for c in spec.couplings:
        q[PREFIX + c.follower] = c.ratio * q[PREFIX + c.leader]
    if mode == "arm":
        q |= {n: float(v) for n, v in zip(UR.JOINT_NAMES, rng.uniform(-np.pi, np.pi, 6))}
    return q


def _check(mode: str, hand: str, q: Mapping[str, float]) -> None:
    if mode not in MODES:
        raise UnknownNameError("mode", mode, MODES)
    spec = hand_spec(hand)
    known = {PREFIX + j.name for f in spec.fingers for s in f.segments for j in s.joints} | (set(UR.JOINT_NAMES) if mode == "arm" else set())
    unknown = sorted(set(q) - known)
    if unknown:
        raise UnknownNameError("joint", unknown[0], sorted(known))


def mujoco_frames(mode: str, hand: str, q: Mapping[str, float], hand_pose: tuple[float, ...]) -> Frames:
    _check(mode, hand, q)
    m = build_spec(WorldLayout(mode=mode, hand=hand, hand_pose=hand_pose), 0.002).compile()
    d = mujoco.MjData(m)
    if mode == "handheld":
        adr = m.joint("hand/free").qposadr[0]
        d.qpos[adr : adr + 7] = hand_pose
    for name, v in q.items():
        d.qpos[m.joint(name).qposadr[0]] = v
    mujoco.mj_kinematics(m, d)
    out: Frames = {}
    for name in frame_names(mode, hand):
        if name == UR.FLANGE_SITE:
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, d.site(name).xmat)
            out[name] = (d.site(name).xpos.copy(), quat)
        else:
            out[name] = (d.body(name).xpos.copy(), d.body(name).xquat.copy())
    return out


def bullet_frames(mode: str, hand: str, q: Mapping[str, float], hand_pose: tuple[float, ...]) -> Frames:
    _check(mode, hand, q)
    world = build_world(WorldLayout(mode=mode, hand=hand, hand_pose=hand_pose), 0.002)
    try:
        for name, v in q.items():
            world.client.resetJointState(world.robot, world.joints[name], v)
        return {name: world.link_pose(name) for name in frame_names(mode, hand)}
    finally:
        world.close()


def frame_errors(a: Frames, b: Frames) -> dict[str, tuple[float, float]]:
    """Per frame: (position error m, rotation error rad) between two posings."""
    out = {}
    for name, (pa, qa) in a.items():
        pb_, qb = b[name]
        dot = min(1.0, abs(float(np.dot(qa / np.linalg.norm(qa), qb / np.linalg.norm(qb)))))
        out[name] = (float(np.linalg.norm(pa - pb_)), 2.0 * float(np.arccos(dot)))
    return out

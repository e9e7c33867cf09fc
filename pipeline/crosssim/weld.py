"""MuJoCo's handheld weld as a spring: its stiffness along each hand axis, measured on MuJoCo's model.

MuJoCo's soft weld (solref 0.005, solimp 0.95-0.99, pipeline/sim/world.py) yields in proportion to
the effective mass its constraint rows see, so it is soft across the palm and along the fingers
(about 1 kN/m on xhand) and stiff along the palm normal. The PyBullet twin's weld (actuation.SoftWeld)
uses the same stiffness, measured here once per hand: a force (torque) on the free hand base along
one hand axis, the offset it settles at.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from pipeline.sim.hand import BASE_BODY
from pipeline.sim.world import WorldLayout, build_spec

PROBE_FORCE_N, PROBE_TORQUE_NM = 20.0, 0.5
PROBE_STEPS = 960  # 2 s at 480 Hz: the offset has settled
WELD_DAMPING_RATIO = 0.15  # MuJoCo's weld overshoots a force step by ~60 %: lightly damped
IDENTITY_POSE = (0.05, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0)  # hand axes = world axes


@functools.cache
def weld_stiffness(hand: str) -> tuple[np.ndarray, np.ndarray]:
    """((3,) N/m, (3,) N m/rad): MuJoCo's weld stiffness along the hand's x, y, z axes."""
    m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=IDENTITY_POSE), 1 / 480).compile()
    d = mujoco.MjData(m)
    b = m.body(BASE_BODY).id
    lin, rot = np.zeros(3), np.zeros(3)
    for axis in range(3):
        for out, slot, load in ((lin, axis, PROBE_FORCE_N), (rot, 3 + axis, PROBE_TORQUE_NM)):
            mujoco.mj_resetData(m, d)
            d.xfrc_applied[b, slot] = load
            for _ in range(PROBE_STEPS):
                mujoco.mj_step(m, d)
            if slot < 3:
                offset = float(d.xpos[b][axis] - IDENTITY_POSE[axis])
            else:
                turn = np.zeros(3)
                mujoco.mju_subQuat(turn, d.xquat[b], np.array(IDENTITY_POSE[3:]))
                offset = float(turn[axis])
            out[axis] = load / offset
    return lin, rot

"""Forward kinematics of the UR3e with a hand: the hand base (wrist) pose a set of arm joint angles gives.

Both simulators report it as the observation `ee_command`: the pose the arm's current joint targets
put the hand at, which a moving arm trails by its servo lag. A controller knows its own command, so
a policy may read it; the arm-hand policies read its offset from the measured pose
(pipeline/data/recording.py). One kinematic model per hand, compiled once per process.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import BASE_BODY
from pipeline.sim.world import WorldLayout, build_spec


@functools.lru_cache(maxsize=4)
def _model(hand: str) -> tuple[mujoco.MjModel, np.ndarray, int]:
    model = build_spec(WorldLayout(mode="arm", hand=hand), 0.002).compile()
    qadr = np.array([model.joint(j).qposadr[0] for j in UR.JOINT_NAMES])
    return model, qadr, model.body(BASE_BODY).id


class ArmKinematics:
    """`pose(q_arm)` -> (7,) float32 [x, y, z, qw, qx, qy, qz] of the hand base in the world."""

    def __init__(self, hand: str) -> None:
        self.model, self.qadr, self.body = _model(hand)
        self.data = mujoco.MjData(self.model)

    def pose(self, q_arm: np.ndarray) -> np.ndarray:
        self.data.qpos[self.qadr] = q_arm
        mujoco.mj_kinematics(self.model, self.data)
        return np.concatenate([self.data.xpos[self.body], self.data.xquat[self.body]]).astype(np.float32)

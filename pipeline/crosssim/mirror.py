"""MuJoCo's renderer on PyBullet's state: the cameras of a Bullet world drawn by MuJoCo.

A vision policy evaluated in the PyBullet twin meets two changes at once, the contact model and the
renderer (Bullet's TinyRenderer: other shading, no shadows). This rig keeps the renderer: before each
render it copies the Bullet world's pose of everything that moves (the hand base or the arm's
joints, the finger joints, every object's body frame) into a MuJoCo model of the same layout and
draws MuJoCo's own cameras (pipeline/sim/cameras.CameraRig), so images differ from a MuJoCo
rollout's only by where the physics put things. Kinematics only: MuJoCo's dynamics never run.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.config import SimConfig
from pipeline.crosssim.world import BulletWorld
from pipeline.sim.cameras import CameraRig
from pipeline.sim.hand import BASE_BODY
from pipeline.sim.world import WorldLayout, build_spec, object_body_name

HAND_FREE_JOINT = "hand/free"  # the handheld hand base's free joint in MuJoCo's model


class MuJoCoMirrorRig:
    """CameraRig's interface (render / blank / close) for a BulletWorld, drawn by MuJoCo."""

    def __init__(self, world: BulletWorld, layout: WorldLayout, sim: SimConfig) -> None:
        self.world = world
        m = build_spec(layout, sim.timestep, (sim.image_height, sim.image_width)).compile()
        self.model, self.data = m, mujoco.MjData(m)
        hinges = _hinges(m)
        self._joints = {name: m.joint(name).qposadr[0] for name in world.joints if name in hinges}
        self._objects = [m.joint(f"{object_body_name(k)}_joint").qposadr[0] for k in range(len(world.objects))]
        self._free = m.joint(HAND_FREE_JOINT).qposadr[0] if layout.mode == "handheld" else None
        self._rig = CameraRig(m, sim.cameras, sim.image_height, sim.image_width, sim.shadows)

    def sync(self) -> None:
        """MuJoCo's qpos from the Bullet world now, then its kinematics (and cameras, lights)."""
        w, q = self.world, self.data.qpos
        states = w.client.getJointStates(w.robot, [w.joints[n] for n in self._joints])
        for adr, s in zip(self._joints.values(), states):
            q[adr] = s[0]
        if self._free is not None:
            pos, quat = w.link_pose(BASE_BODY)
            q[self._free : self._free + 7] = np.concatenate([pos, quat])
        for k, adr in enumerate(self._objects):
            pos, quat = w.object_pose(k)
            q[adr : adr + 7] = np.concatenate([pos, quat])
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def render(self) -> dict[str, np.ndarray]:
        self.sync()
        return self._rig.render(self.data)

    def blank(self) -> dict[str, np.ndarray]:
        return self._rig.blank()

    def close(self) -> None:
        self._rig.close()


def _hinges(m: mujoco.MjModel) -> set[str]:
    """Names of the model's hinge joints: the fingers', and the arm's in arm mode."""
    return {m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}

"""BulletDexEnv: DexEnv's world and contract in PyBullet, so any hand or arm policy runs in both.

It is a DexEnv: the same constructor, action and observation spaces, `reset(seed=..., options=...)`
(the same seeded object draw and scene layout, the same `objects` / `hand_pose` options), DexEnv's own
`step(action)` with its keys and semantics (held targets, NaN rejection, the (k, 6) arm stream and its
rate limit, `object_load`, occlusion) over Bullet's hooks, the same observation keys, shapes, dtypes,
units and frames, and the same `info` (success signals, physics health, rejected commands). Only the
physics underneath is Bullet's: `model` and `data` stay None, `world` holds the PyBullet handles.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.config import SimConfig
from pipeline.crosssim.actuation import SoftWeld, add_couplings, apply_object_gravity, robot_servos
from pipeline.crosssim.success import BulletHealth, BulletSuccessTracker
from pipeline.crosssim.tactile import BulletTactileSensor
from pipeline.crosssim.world import GRAVITY, BulletWorld, build_world
from pipeline.guard import CommandGuard
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.env import SETTLE_S, DexEnv, EnvOptions
from pipeline.sim.hand import BASE_BODY, PREFIX
from pipeline.sim.kinematics import ArmKinematics
from pipeline.sim.objects import Catalog
from pipeline.sim.world import WorldLayout

SIMULATOR = "pybullet"


class BulletDexEnv(DexEnv):
    simulator = SIMULATOR
    renderer = "pybullet"  # who draws the cameras: Bullet's TinyRenderer, or "mujoco" (pipeline/crosssim/mirror.py)
    # PyBullet physics steps per MuJoCo physics step (sim.timestep). At MuJoCo's 1/480 s the
    # operator's weld holds the hand's rotation at only 60-125 N m/rad (SoftWeld's stability cap grows
    # as 1/dt^2) against MuJoCo's 414: a thumb pressed on the table tilts the hand 11 degrees where
    # MuJoCo's tilts 1.5. A finer step would fix that, at 3x the cost of every Bullet run; with the
    # weld's reference tracking it no longer breaks grasps (12/14 cylinders held as in MuJoCo at 3, 14/14
    # at 1; before it, 1/14 at 3: the stiffer spring jumped to each new target), so it stays at 1.
    PHYSICS_REFINEMENT = 1

    def __init__(self, sim: SimConfig, catalog: Catalog, options: EnvOptions = EnvOptions()) -> None:
        super().__init__(sim, catalog, options)
        self.world: BulletWorld | None = None

    # ------------------------------------------------------------ episode

    # ------------------------------------------------------------ the simulator under DexEnv.step()

    def _ready(self) -> bool:
        return self.world is not None

    def _set_hand_target(self, target: np.ndarray) -> None:
        self._hand_target = target  # the servos read it every physics step

    def _set_base_target(self, pose: np.ndarray) -> None:
        self.weld.target = pose

    def _set_arm_target(self, target: np.ndarray) -> None:
        self._arm_target = target

    def _begin_tick(self) -> None:
        self._tick_loads = self._loads()

    def _physics_steps(self, n: int) -> None:
        for _ in range(n * self.PHYSICS_REFINEMENT):
            self._physics_step(self._tick_loads)

    def _update_health(self) -> None:
        self.health.update(self.world, self.time)

    def close(self) -> None:
        super().close()
        if getattr(self, "world", None) is not None:
            self.world.close()
            self.world = None

    # ------------------------------------------------------------ internals

    def _build(self, layout: WorldLayout) -> None:
        self.close()
        self.world = w = build_world(layout, self.sim.timestep / self.PHYSICS_REFINEMENT)
        c = w.client
        self.servos = robot_servos(w, self.hand)
        self.couplings = add_couplings(w, self.hand)
        self._hand_target = self.hand.open_targets()
        self._hand_joints = [w.joints[j] for j in self.hand_names.joints]
        start = dict(zip((PREFIX + a.joint for a in self.hand.actuators), self._hand_target))
        for cp in self.hand.couplings:
            start[PREFIX + cp.follower] = cp.ratio * start.get(PREFIX + cp.leader, 0.0)
        for name, q in start.items():
            c.resetJointState(w.robot, w.joints[name], q)
        self.weld = SoftWeld(w, self.sim.hand, np.asarray(layout.hand_pose, dtype=float)) if layout.mode == "handheld" else None
        if layout.mode == "arm":
            self._arm_joints = [w.joints[j] for j in UR.JOINT_NAMES]
            self._arm_rate = np.array(UR.JOINT_SPEED_LIMIT) * self.dt
            self._arm_target = np.array(layout.arm_q, dtype=float)
            self._kinematics = ArmKinematics(self.sim.hand)
        self._tactile = BulletTactileSensor(w, self.hand) if self.sim.tactile else None
        self.guard, self.health = CommandGuard(), BulletHealth()
        for _ in range(int(round(SETTLE_S * self.PHYSICS_REFINEMENT / self.sim.timestep))):
            self._physics_step(None)
        self.health.update(w, 0.0)
        hand_links = {i for name, i in w.links.items() if name.startswith(PREFIX)}
        thumb = {i for name, i in w.links.items() if name.startswith(PREFIX) and "thumb" in name}
        self.success = BulletSuccessTracker(w, hand_links, thumb, float(w.object_pose(0)[0][2]), self.dt, layout.target_region)
        if self.sim.render and self.renderer == "mujoco":
            from pipeline.crosssim.mirror import MuJoCoMirrorRig

            self._cameras = MuJoCoMirrorRig(w, layout, self.sim)
        elif self.sim.render:
            from pipeline.crosssim.cameras import BulletCameraRig

            self._cameras = BulletCameraRig(w, self.sim.hand, self.sim.cameras, self.sim.image_height, self.sim.image_width)

    def _physics_step(self, loads: list[float] | None) -> None:
        target = self._hand_target if self.options.mode != "arm" else np.concatenate([self._hand_target, self._arm_target])
        self.servos.target = target
        q, qd = self.servos.state()
        self.servos.apply(q, qd)
        if self.weld is not None:
            self.weld.apply()
        apply_object_gravity(self.world, loads)
        self.world.client.stepSimulation()

    def _loads(self) -> list[float] | None:
        """The `object_load` option: the downward pull on the target for this tick (N), as DexEnv's."""
        load = self.options.object_load
        if load is None:
            return None
        start, end, fraction = load
        loads = [0.0] * len(self.world.objects)
        if start <= self.time < end:
            loads[0] = fraction * self.world.object_mass[0] * GRAVITY
        return loads

    def _joint_positions(self, joints: list[int]) -> np.ndarray:
        return np.array([s[0] for s in self.world.client.getJointStates(self.world.robot, joints)])

    def _observe(self) -> Mapping[str, np.ndarray]:
        w = self.world
        n = self.hand.n_actuators
        obs: dict[str, np.ndarray] = {
            "hand_qpos": self._joint_positions(self._hand_joints).astype(np.float32),
            "hand_effort": self.servos.force[:n].astype(np.float32),
            "hand_target": self._hand_target.astype(np.float32),
            "ee_pose": np.concatenate(w.link_pose(BASE_BODY)).astype(np.float32),
            "object_pose": np.concatenate(w.object_pose(0)).astype(np.float32),
        }
        if self.options.mode == "arm":
            obs["arm_qpos"] = self._joint_positions(self._arm_joints).astype(np.float32)
            obs["arm_target"] = self._arm_target.astype(np.float32)
            obs["ee_command"] = self._kinematics.pose(self._arm_target)
        self._put_tactile(obs)
        if self._cameras is not None:
            occ = self.options.occlusion
            occluded = occ is not None and occ[0] <= self.time < occ[1]
            images = self._cameras.blank() if occluded or not self.render_images else self._cameras.render()
            for cam, img in images.items():
                obs[f"image_{cam}"] = img
        return self._deferring(obs)

    def _read_tactile(self) -> dict[str, np.ndarray]:
        t = self._tactile.read()
        return {"tactile_raw": t.raw, "tactile_force": t.force, "tactile_slip": t.slip}

    def _info(self) -> dict[str, Any]:
        s = self.success.update()
        return {
            "time_s": self.time, "success": s.as_dict(), "objects": [o.name for o in self.layout.objects],
            "physics": self.health.as_dict(), "rejected_commands": self.guard.counts(),
        }  # fmt: skip


class BulletDexEnvMuJoCoImages(BulletDexEnv):
    """PyBullet's physics, MuJoCo's renderer: a vision policy's cross-simulator run with the contact
    model changed and the images drawn as in MuJoCo (pipeline/crosssim/mirror.py)."""

    renderer = "mujoco"

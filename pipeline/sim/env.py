"""DexEnv: the Gymnasium-style simulated world every stage runs in (30 Hz control, dict obs).

Modes: `handheld` (the hand on a free-floating base that follows a 6-DoF pose target, the paper's
handheld grasp setup) and `arm` (the hand on the UR3e at the table). Scenes come from the scene
registry (pipeline/sim/scenes.py). Actions are dicts: `hand` (n_hand,) joint targets in rad, plus
`arm` (6,) joint targets in rad (arm mode, rate-limited to the UR3e joint speeds; a (k, 6) stream
of k targets spreads them evenly over the tick, as a 90 Hz teleop loop sends them) or `base` (7,)
hand pose target [x, y, z, qw, qx, qy, qz] in the world (handheld mode). Missing keys hold the
previous target, and so does a command with NaN or Inf (it is rejected and counted in
`info["rejected_commands"]`: pipeline/guard.py). After every tick MuJoCo's warning counters are read
into `info["physics"]` (pipeline/sim/health.py): an episode that hit one is unstable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pipeline.config import SimConfig
from pipeline.errors import UnknownNameError
from pipeline.guard import CommandGuard, finite
from pipeline.seeding import rng as make_rng
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import BASE_BODY, hand_spec, joint_range
from pipeline.sim.hand import names as hand_names
from pipeline.sim.health import PhysicsHealth
from pipeline.sim.kinematics import ArmKinematics
from pipeline.sim.objects import Catalog
from pipeline.sim.observation import DEFERRED, Observation
from pipeline.sim.physics import matrix_from_quat
from pipeline.sim.scenes import SCENE_OBJECT_COUNT, SCENES, SceneLayout, make_scene
from pipeline.sim.success import SuccessTracker
from pipeline.sim.tactile import TactileSensor
from pipeline.sim.world import HAND_MOCAP, MODES, WorldLayout, build_spec, object_body_name

SETTLE_S = 0.3  # physics time before the first observation, so objects come to rest
HANDHELD_START = (0.05, 0.0, 0.30)  # m, hand wrist above the workspace, palm down
PALM_DOWN_QUAT = (0.5, -0.5, 0.5, -0.5)  # hand z (fingers) -> world +x, hand y (palmar) -> world -z
TACTILE_KEYS = ("tactile_raw", "tactile_force", "tactile_slip")


OCCLUSION_TRIGGERS = ("time", "grasp_start")
GRASP_START_RAD = 0.15  # the hand's command this far from the open pose (any joint): the grasp has started


@dataclass(frozen=True)
class CameraOcclusion:
    """Cameras blacked out on a schedule: from `start_s` after the trigger (`time`: the episode's start;
    `grasp_start`: the first tick the hand's command leaves the open pose by GRASP_START_RAD) for
    `duration_s` (None: to the end). The same schedule for every policy, so occluded trials stay paired."""

    cameras: tuple[str, ...]
    trigger: str = "grasp_start"
    start_s: float = 0.0
    duration_s: float | None = None

    def __post_init__(self) -> None:
        if self.trigger not in OCCLUSION_TRIGGERS:
            raise UnknownNameError("occlusion trigger", self.trigger, OCCLUSION_TRIGGERS)

    def covers(self, t: float, grasp_start: float | None) -> bool:
        t0 = 0.0 if self.trigger == "time" else grasp_start
        if t0 is None:
            return False
        start = t0 + self.start_s
        return start <= t + 1e-9 and (self.duration_s is None or t < start + self.duration_s - 1e-9)


@dataclass(frozen=True)
class EnvOptions:
    """What an episode looks like; everything else comes from SimConfig."""

    mode: str = "handheld"
    scene: str = "single"
    placement: str = "default"
    split: str = "hand_train"  # objects are drawn from this split when not named
    n_objects: int = 1
    occlusion: tuple[float, float] | None = None  # images blacked out for t in [start, end) s
    camera_occlusion: tuple[CameraOcclusion, ...] = ()  # per-camera schedules, by time or by event
    object_load: tuple[float, float, float] | None = None  # (start, end, fraction): a downward pull of fraction x its weight on the target for t in [start, end) s
    max_time_s: float = 20.0


def object_in_hand(obs: Mapping[str, np.ndarray]) -> np.ndarray:
    """(3,) target object position in the hand base frame, m (from `object_pose` and `ee_pose`)."""
    R = matrix_from_quat(obs["ee_pose"][3:].astype(float))
    return R.T @ (obs["object_pose"][:3].astype(float) - obs["ee_pose"][:3].astype(float))


class DexEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, sim: SimConfig, catalog: Catalog, options: EnvOptions = EnvOptions()) -> None:
        if options.mode not in MODES:
            raise UnknownNameError("mode", options.mode, MODES)
        if options.scene not in SCENES:
            raise UnknownNameError("scene", options.scene, sorted(SCENES))
        self.sim, self.catalog, self.options = sim, catalog, options
        self.hand = hand_spec(sim.hand)
        self.hand_names = hand_names(self.hand)
        self.dt = 1.0 / sim.control_hz
        n = self.hand.n_actuators
        lo = np.array([self._joint_range(j)[0] for j in self.hand_names.joints], dtype=np.float32)
        hi = np.array([self._joint_range(j)[1] for j in self.hand_names.joints], dtype=np.float32)
        act: dict[str, gym.Space] = {"hand": gym.spaces.Box(lo, hi, dtype=np.float32)}
        if options.mode == "arm":
            act["arm"] = gym.spaces.Box(-UR.JOINT_LIMIT, UR.JOINT_LIMIT, (6,), dtype=np.float32)
        else:
            act["base"] = gym.spaces.Box(-np.inf, np.inf, (7,), dtype=np.float32)
        self.action_space = gym.spaces.Dict(act)
        self.observation_space = self._obs_space(n)
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self._cameras = None
        self.layout: SceneLayout | None = None
        # False skips rendering for the next observations (their images are black): a rollout sets it
        # on ticks where no policy reads the cameras, e.g. while a VLA executes a planned chunk
        self.render_images = True
        # True defers the taxels: observations are `Observation`s that read them on first access, until
        # the next step (pipeline/sim/observation.py); a rollout that keeps no frames sets it
        self.defer_tactile = False
        self._pending: Observation | None = None

    # ------------------------------------------------------------ episode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Build a new scene. options: `objects` (names; the first is the target), `hand_pose` (7,),
        `target_side` (+1 / -1: the side of a target region, see pipeline/sim/scenes.py; None: drawn)."""
        super().reset(seed=seed)
        self._expire_observation()
        options = options or {}
        rng = make_rng(0 if seed is None else seed, "env.reset")
        names = list(options.get("objects") or self._draw_objects(rng))
        rows = [(name, self.catalog.row(name)) for name in names]
        self.layout = make_scene(self.options.scene, rng, rows, self.options.placement, options.get("target_side"))
        hand_pose = tuple(options.get("hand_pose", (*HANDHELD_START, *PALM_DOWN_QUAT)))
        world = WorldLayout(
            mode=self.options.mode, hand=self.sim.hand, objects=self.layout.objects,
            target_region=self.layout.target_region, hand_pose=hand_pose,
        )  # fmt: skip
        self._build(world)
        self.time = 0.0
        self._open_target = self.hand.open_targets()  # both simulators' _build start the hand here
        self.grasp_start_s: float | None = None  # env time of the first tick the hand's command left the open pose
        return self._observe(), self._info()

    def step(self, action: dict[str, np.ndarray]) -> tuple[dict, float, bool, bool, dict]:
        """One control tick: the action's targets (guarded: a NaN or misshapen command is rejected and
        counted, the last good target held), then `sim.substeps` physics steps. A (k, 6) arm stream
        (e.g. a 90 Hz teleop command stream inside this 30 Hz tick) is applied in k even groups of
        substeps, each target rate-limited to the UR3e joint speeds. The simulator underneath is this
        class's `_set_*` / `_physics_step` hooks (a subclass, e.g. the PyBullet twin, swaps them)."""
        if not self._ready():
            raise RuntimeError("call reset() before step()")
        self._expire_observation()
        if "hand" in action:
            hand = self.guard("hand", action["hand"], (self.hand.n_actuators,))
            if hand is not None:
                self._set_hand_target(np.clip(hand, self.action_space["hand"].low, self.action_space["hand"].high))
                if self.grasp_start_s is None and float(np.abs(self._hand_target - self._open_target).max()) > GRASP_START_RAD:
                    self.grasp_start_s = self.time
        arm_stream = np.zeros((1, 0))
        if "arm" in action:
            if self.options.mode != "arm":
                raise KeyError("action key 'arm' is for arm mode; in handheld mode send a 'base' pose target")
            arm_stream = np.atleast_2d(np.asarray(action["arm"], dtype=float))
            if arm_stream.ndim != 2 or arm_stream.shape[1] != 6:
                raise ValueError(f"action 'arm' must be (6,) or (k, 6) joint targets, got shape {np.shape(action['arm'])}")
        if "base" in action:
            if self.options.mode != "handheld":
                raise KeyError("action key 'base' is for handheld mode; in arm mode send 'arm' joint targets")
            pose = self.guard("base", action["base"], (7,))
            if pose is not None and np.linalg.norm(pose[3:]) > 1e-9:
                self._set_base_target(np.concatenate([pose[:3], pose[3:] / np.linalg.norm(pose[3:])]))
        self._begin_tick()
        groups = np.array_split(np.arange(self.sim.substeps), len(arm_stream))
        for want, group in zip(arm_stream, groups):
            if want.size and not finite(want):
                self.guard.rejected["arm"] += 1  # hold the last good target for this part of the tick
            elif want.size:
                rate = self._arm_rate * len(group) / self.sim.substeps
                self._set_arm_target(self._arm_target + np.clip(want - self._arm_target, -rate, rate))
            self._physics_steps(len(group))
        self.time += self.dt
        self._update_health()
        obs = self._observe()
        info = self._info()
        truncated = self.time >= self.options.max_time_s - 1e-9
        return obs, 0.0, False, truncated, info

    # ------------------------------------------------------------ the simulator under step()

    def _ready(self) -> bool:
        return self.model is not None

    def _set_hand_target(self, target: np.ndarray) -> None:
        self._hand_target = target
        self.data.ctrl[self._hand_act] = target

    def _set_base_target(self, pose: np.ndarray) -> None:
        """The handheld operator's hand pose target (7,), unit quaternion: the weld's mocap body."""
        self.data.mocap_pos[self._mocap] = pose[:3]
        self.data.mocap_quat[self._mocap] = pose[3:]

    def _set_arm_target(self, target: np.ndarray) -> None:
        self._arm_target = target
        self.data.ctrl[self._arm_act] = target

    def _begin_tick(self) -> None:
        self._apply_load()

    def _physics_steps(self, n: int) -> None:
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)

    def _update_health(self) -> None:
        self.health.update(self.model, self.data, self.time)

    def close(self) -> None:
        self._expire_observation()
        if self._cameras is not None:
            self._cameras.close()
            self._cameras = None

    # ------------------------------------------------------------ internals

    def _draw_objects(self, rng: np.random.Generator) -> list[str]:
        pool = self.catalog.names(self.options.split)
        lo, hi = SCENE_OBJECT_COUNT[self.options.scene]
        n = int(np.clip(self.options.n_objects, lo, hi))
        return [str(x) for x in rng.choice(pool, size=n, replace=False)]

    def _build(self, world: WorldLayout) -> None:
        self.close()
        spec = build_spec(world, self.sim.timestep, (self.sim.image_height, self.sim.image_width))
        m = spec.compile()
        d = mujoco.MjData(m)
        self.model, self.data = m, d
        self._hand_act = np.array([m.actuator(a).id for a in self.hand_names.actuators])
        self._hand_qadr = np.array([m.joint(j).qposadr[0] for j in self.hand_names.joints])
        self._hand_target = self.hand.open_targets()
        if world.mode == "arm":
            self._arm_act = np.array([m.actuator(a).id for a in UR.ACTUATOR_NAMES])
            self._arm_qadr = np.array([m.joint(j).qposadr[0] for j in UR.JOINT_NAMES])
            self._arm_rate = np.array(UR.JOINT_SPEED_LIMIT) * self.dt
            self._arm_target = np.array(world.arm_q, dtype=float)
            d.qpos[self._arm_qadr] = self._arm_target
            d.ctrl[self._arm_act] = self._arm_target
            self._kinematics = ArmKinematics(self.sim.hand)  # where the arm's joint targets put the hand
        else:
            self._mocap = m.body(HAND_MOCAP).mocapid[0]
        d.qpos[self._hand_qadr] = self._hand_target
        d.ctrl[self._hand_act] = self._hand_target
        self._tactile = TactileSensor(m, self.hand) if self.sim.tactile else None
        self._base = m.body(BASE_BODY).id
        self._objects = [m.body(object_body_name(i)).id for i in range(len(world.objects))]
        self.guard, self.health = CommandGuard(), PhysicsHealth()
        for _ in range(int(round(SETTLE_S / m.opt.timestep))):
            mujoco.mj_step(m, d)
        self.health.update(m, d, 0.0)
        hand_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith("hand/")}
        thumb = {b for b in hand_bodies if "thumb" in m.body(b).name}
        self.success = SuccessTracker(
            m, self._objects[0], hand_bodies, thumb, float(d.xpos[self._objects[0]][2]), self.dt,
            world.target_region,
        )  # fmt: skip
        if self.sim.render:
            from pipeline.sim.cameras import CameraRig

            self._cameras = CameraRig(m, self.sim.cameras, self.sim.image_height, self.sim.image_width, self.sim.shadows)

    def _apply_load(self) -> None:
        """The `object_load` option: an external downward force on the target while its window is open."""
        load = self.options.object_load
        if load is None:
            return
        start, end, fraction = load
        body = self._objects[0]
        weight = float(self.model.body_subtreemass[body]) * -float(self.model.opt.gravity[2])
        self.data.xfrc_applied[body, :] = 0.0
        if start <= self.time < end:
            self.data.xfrc_applied[body, 2] = -fraction * weight

    def _joint_range(self, joint: str) -> tuple[float, float]:
        return joint_range(self.hand, joint.removeprefix("hand/"))

    def _observe(self) -> Mapping[str, np.ndarray]:
        d = self.data
        obs: dict[str, np.ndarray] = {
            "hand_qpos": d.qpos[self._hand_qadr].astype(np.float32),
            "hand_effort": d.actuator_force[self._hand_act].astype(np.float32),
            "hand_target": self._hand_target.astype(np.float32),
            "ee_pose": np.concatenate([d.xpos[self._base], d.xquat[self._base]]).astype(np.float32),
            "object_pose": np.concatenate([d.xpos[self._objects[0]], d.xquat[self._objects[0]]]).astype(np.float32),
        }
        if self.options.mode == "arm":
            obs["arm_qpos"] = d.qpos[self._arm_qadr].astype(np.float32)
            obs["arm_target"] = self._arm_target.astype(np.float32)
            obs["ee_command"] = self._kinematics.pose(self._arm_target)
        self._put_tactile(obs)
        if self._cameras is not None:
            occ = self.options.occlusion
            occluded = occ is not None and occ[0] <= self.time < occ[1]
            images = self._cameras.blank() if occluded or not self.render_images else self._cameras.render(d)
            dark = {c for o in self.options.camera_occlusion if o.covers(self.time, getattr(self, "grasp_start_s", None)) for c in o.cameras}
            for cam, img in images.items():
                obs[f"image_{cam}"] = np.zeros_like(img) if cam in dark else img
        return self._deferring(obs)

    def _read_tactile(self) -> dict[str, np.ndarray]:
        """The taxels of the present state: raw (tips, R, C, 3), force (tips, 3), slip (tips,)."""
        t = self._tactile.read(self.data)
        return {"tactile_raw": t.raw, "tactile_force": t.force, "tactile_slip": t.slip}

    def _put_tactile(self, obs: dict[str, Any]) -> None:
        """The taxels into `obs` (in their place among its keys), or their placeholders under defer_tactile."""
        if self._tactile is not None:
            obs.update(dict.fromkeys(TACTILE_KEYS, DEFERRED) if self.defer_tactile else self._read_tactile())

    def _deferring(self, obs: dict[str, Any]) -> Mapping[str, np.ndarray]:
        """`obs` itself, or under defer_tactile an `Observation` reading the taxels on first access until the next step."""
        if self._tactile is None or not self.defer_tactile:
            return obs
        self._pending = Observation(obs, self._read_tactile, self.time)
        return self._pending

    def _expire_observation(self) -> None:
        if self._pending is not None:
            self._pending.expire()
            self._pending = None

    def _info(self) -> dict[str, Any]:
        s = self.success.update(self.data)
        return {
            "time_s": self.time, "success": s.as_dict(), "objects": [o.name for o in self.layout.objects],
            "physics": self.health.as_dict(), "rejected_commands": self.guard.counts(),
        }  # fmt: skip

    def _obs_space(self, n: int) -> gym.spaces.Dict:
        f32 = np.float32
        box = lambda *shape: gym.spaces.Box(-np.inf, np.inf, shape, dtype=f32)  # noqa: E731
        spaces: dict[str, gym.Space] = {
            "hand_qpos": box(n), "hand_effort": box(n), "hand_target": box(n), "ee_pose": box(7), "object_pose": box(7),
        }  # fmt: skip
        if self.options.mode == "arm":
            spaces |= {"arm_qpos": box(6), "arm_target": box(6), "ee_command": box(7)}
        if self.sim.tactile:
            p = self.hand.pad
            spaces |= {"tactile_raw": box(len(self.hand.fingers), p.rows, p.cols, 3), "tactile_force": box(len(self.hand.fingers), 3), "tactile_slip": box(len(self.hand.fingers))}
        if self.sim.render:
            for cam in self.sim.cameras:
                spaces[f"image_{cam}"] = gym.spaces.Box(0, 255, (self.sim.image_height, self.sim.image_width, 3), dtype=np.uint8)
        return gym.spaces.Dict(spaces)

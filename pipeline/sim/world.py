"""Assembles a MuJoCo model: table, lights, scene cameras, the robot in a mode, and the objects."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from pipeline.errors import UnknownNameError
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.arm import add_ur3e
from pipeline.sim.hand import BASE_BODY as HAND_BASE
from pipeline.sim.hand import add_hand, hand_spec, look_at_quat
from pipeline.sim.physics import CONTACT_SOLIMP, CONTACT_SOLREF, WORLD_COLLISION, apply_solver_options, quat_from_axis_angle

Mode = Literal["handheld", "arm"]
MODES: tuple[str, ...] = ("handheld", "arm")

TABLE_HALF = (0.45, 0.45, 0.02)  # table top; its surface is the world's z = 0
WORKSPACE_CENTER = (0.05, 0.0)  # where objects are placed (x, y), m
ARM_BASE_POS = (-0.32, 0.0, 0.0)
ARM_BASE_YAW = np.pi  # the DH chain reaches along its base -x at q = 0; face it toward the workspace
HAND_MOCAP = "hand_target"
TARGET_REGION = "target_region"
# D435i colour stream: 69 x 42 deg; the scene cameras look at the workspace from two sides.
SCENE_CAMERAS = {
    "scene_left": dict(eye=(0.50, 0.42, 0.42), target=(0.05, 0.0, 0.04), fovy=42.0),
    "scene_right": dict(eye=(0.50, -0.42, 0.42), target=(0.05, 0.0, 0.04), fovy=42.0),
}
# Hand on the flange: wrist at the tool flange, fingers along the flange z axis.
RENDER_SLICES, RENDER_STACKS = 16, 8  # MuJoCo defaults 28, 16
FLANGE_TO_HAND_QUAT = tuple(quat_from_axis_angle((0, 0, 1), np.pi / 2))


@dataclass(frozen=True)
class PlacedObject:
    """An object of the catalog placed in the scene at a pose (body origin = bounding-box centre)."""

    name: str  # catalog name
    row: object  # catalog row (pandas Series or mapping)
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class WorldLayout:
    """What to build: mode, hand, objects and (optionally) a target region."""

    mode: Mode
    hand: str
    objects: tuple[PlacedObject, ...] = ()
    target_region: tuple[float, float, float] | None = None  # centre x, y and half-size, m
    hand_pose: tuple[float, ...] = (0.05, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0)  # handheld start pos+quat
    arm_q: tuple[float, ...] = UR.HOME_Q
    extra_cameras: dict[str, dict] = field(default_factory=dict)


def object_body_name(index: int) -> str:
    return f"obj{index}"


def build_spec(layout: WorldLayout, timestep: float, image_size: tuple[int, int] = (96, 128)) -> mujoco.MjSpec:
    """The MjSpec of a scene; compile with `.compile()`."""
    if layout.mode not in MODES:
        raise UnknownNameError("mode", layout.mode, MODES)
    spec = mujoco.MjSpec()
    spec.modelname = f"dexcopilot_{layout.mode}"
    apply_solver_options(spec, timestep)
    spec.visual.quality.offsamples = 0
    # Coarser tessellation of capsules/cylinders/spheres: half the software-GL cost at these image sizes.
    spec.visual.quality.numslices = RENDER_SLICES
    spec.visual.quality.numstacks = RENDER_STACKS
    spec.visual.global_.offwidth = max(640, image_size[1])
    spec.visual.global_.offheight = max(480, image_size[0])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    _add_table(spec, layout)
    for name, cam in (SCENE_CAMERAS | layout.extra_cameras).items():
        spec.worldbody.add_camera(
            name=name, pos=list(cam["eye"]), quat=list(look_at_quat(cam["eye"], cam["target"])), fovy=cam["fovy"]
        )
    hand = hand_spec(layout.hand)
    if layout.mode == "handheld":
        target = spec.worldbody.add_body(name=HAND_MOCAP, mocap=True, pos=list(layout.hand_pose[:3]), quat=list(layout.hand_pose[3:]))
        target.add_site(name=HAND_MOCAP + "_site", size=[0.004, 0, 0], rgba=[1, 0, 0, 0])
        base = add_hand(spec, spec.worldbody, hand, pos=layout.hand_pose[:3], quat=layout.hand_pose[3:])
        base.add_freejoint(name="hand/free")
        weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1=HAND_MOCAP, name2=HAND_BASE)
        weld.objtype = mujoco.mjtObj.mjOBJ_BODY
        weld.solref = [0.005, 1.0]
        weld.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
    else:
        link6 = add_ur3e(spec, ARM_BASE_POS, yaw=ARM_BASE_YAW)
        add_hand(spec, link6, hand, pos=(0.0, 0.0, UR.DH_D[5]), quat=FLANGE_TO_HAND_QUAT)
    if layout.objects:
        from pipeline.sim.object_geometry import add_object
    for i, obj in enumerate(layout.objects):
        add_object(spec, obj.row, name=object_body_name(i), pos=obj.pos, quat=obj.quat)
    if layout.target_region is not None:
        x, y, h = layout.target_region
        spec.worldbody.add_geom(
            name=TARGET_REGION, type=mujoco.mjtGeom.mjGEOM_BOX, size=[h, h, 0.0005], pos=[x, y, 0.0005],
            rgba=[0.2, 0.8, 0.3, 0.35], contype=0, conaffinity=0,
        )
    return spec


# The table shares the objects' contact priority (1), so MuJoCo mixes object-table contacts by taking
# the larger of each: the object's own sliding friction (the table's is below every catalog value),
# condim 6 and the table's rolling resistance. Without rolling resistance a released ball or a
# tipped bottle rolls on forever. [sliding, torsional, rolling (m): ~3 % of a 7 cm ball's radius]
TABLE_FRICTION = (0.3, 0.01, 0.002)


def _add_table(spec: mujoco.MjSpec, layout: WorldLayout) -> None:
    spec.worldbody.add_light(name="key", pos=[0.3, 0.2, 1.5], dir=[-0.2, -0.1, -1], diffuse=[0.6, 0.6, 0.6], castshadow=False)
    # The table top collides as a plane (analytic contacts with every primitive, much cheaper than
    # box-vs-convex), so nothing falls off it; the box is what the cameras see.
    spec.worldbody.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[TABLE_HALF[0], TABLE_HALF[1], 0.05],
        pos=[WORKSPACE_CENTER[0] - 0.05, 0.0, 0.0], rgba=[0.62, 0.5, 0.38, 1],
        condim=6, friction=list(TABLE_FRICTION), priority=1, solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP, **WORLD_COLLISION,
    )
    spec.worldbody.add_geom(
        name="table_body", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TABLE_HALF),
        pos=[WORKSPACE_CENTER[0] - 0.05, 0.0, -TABLE_HALF[2] - 0.0005], rgba=[0.62, 0.5, 0.38, 1],
        contype=0, conaffinity=0,
    )


"""Assembles the PyBullet twin of a WorldLayout: table, robot (handheld hand or UR3e + hand), objects.

Gravity acts on the objects only (applied every physics step): every robot body is gravity-
compensated in MuJoCo (gravcomp = 1), so here the robot feels none.

Friction: MuJoCo's priorities give object-hand and object-table contacts the object's catalog
friction f and hand-table contacts the table's 0.3; Bullet multiplies the two bodies' coefficients.
Hand and table carry sqrt(0.3) and an object f / sqrt(0.3), so all three products are MuJoCo's
(object-object contacts, only in clutter, get f1 f2 / 0.3 where MuJoCo takes max(f1, f2)).
Torsional 0.01 is shared out the same way. Rolling resistance: Bullet combines it as
r1 f2 + r2 f1; MuJoCo has it (0.002 m, the table's condim 6) on object-table contacts only, none on
object-hand (condim 4). So the objects carry none and the table r = 0.002 sqrt(0.3) / f of the
target object: exact for the target on the table and for every hand contact (in clutter the other
objects roll on the table with 0.002 f / f_target; the hand on the table with 0.0006 / f_target).
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb
from pybullet_utils.bullet_client import BulletClient

from pipeline.crosssim.urdf import arm_urdf, hand_urdf, object_urdf
from pipeline.errors import UnknownNameError
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import hand_spec
from pipeline.sim.object_geometry import OBJECT_CONTACT
from pipeline.sim.physics import quat_from_axis_angle
from pipeline.sim.world import ARM_BASE_POS, ARM_BASE_YAW, FLANGE_TO_HAND_QUAT, MODES, TABLE_FRICTION, TABLE_HALF, WORKSPACE_CENTER, WorldLayout

GRAVITY = 9.81  # m/s^2, MuJoCo's default
SOLVER_ITERATIONS = 50  # as MuJoCo's SOLVER_OPTIONS["iterations"]
ROBOT_TABLE_FRICTION = math.sqrt(TABLE_FRICTION[0])  # hand and table: their product is MuJoCo's hand-table 0.3
URDF_FLAGS = pb.URDF_USE_INERTIA_FROM_FILE


class Client(BulletClient):
    """A BulletClient that binds each PyBullet function to its physics client once.

    BulletClient's `__getattr__` builds a new `functools.partial` on every attribute access (about 20
    per physics step of a trial); the first one is kept here as an instance attribute, so later
    accesses skip `__getattr__`. The calls are the same.
    """

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        if name != "disconnect" and isinstance(attribute, functools.partial):
            self.__dict__[name] = attribute
        return attribute


def to_xyzw(q: np.ndarray | tuple) -> tuple[float, float, float, float]:
    return (float(q[1]), float(q[2]), float(q[3]), float(q[0]))


def to_wxyz(q: tuple | list) -> np.ndarray:
    return np.array([q[3], q[0], q[1], q[2]], dtype=float)


@dataclass
class BulletWorld:
    """Handles into one PyBullet world (its own physics client)."""

    client: BulletClient
    mode: str
    robot: int  # the hand (handheld) or the arm with the hand on it
    links: dict[str, int]  # MuJoCo body name -> link index (-1: the robot's base link)
    joints: dict[str, int]  # MuJoCo joint name -> joint index
    objects: list[int]
    object_mass: list[float]
    # body -> (pos, orn xyzw) of its base link frame in its centre-of-mass frame: PyBullet reports a
    # base's COM frame, and getDynamicsInfo's inertial frame is not filled in for maximal-coordinate bodies
    frame_in_com: dict[int, tuple] = field(default_factory=dict)
    # (body, link) -> the quaternion last reported: PyBullet's sign is arbitrary from call to call,
    # MuJoCo's moves continuously from the pose a body was built at, so reported quaternions keep to
    # the hemisphere of the last one (a base starts at its load quaternion's)
    last_quat: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    tmp: tempfile.TemporaryDirectory | None = field(default=None, repr=False)

    def close(self) -> None:
        try:
            self.client.disconnect()
        except pb.error:
            pass
        if self.tmp is not None:
            self.tmp.cleanup()
            self.tmp = None

    def link_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(pos (3,), quat (4,) w-x-y-z) of a robot link's frame (a MuJoCo body's frame) in the world."""
        i = self.links[name]
        if i < 0:
            return self.base_frame(self.robot)
        s = self.client.getLinkState(self.robot, i, computeForwardKinematics=1)
        return np.array(s[4]), self._continuous(self.robot, i, to_wxyz(s[5]))

    def object_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(pos, quat w-x-y-z) of object k's body frame (its bounding-box centre, as in MuJoCo)."""
        return self.base_frame(self.objects[k])

    def base_frame(self, body: int, com: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(pos, quat w-x-y-z) of a body's base link frame in the world; `com`: its
        getBasePositionAndOrientation of this step, when the caller has read it already."""
        com_pos, com_orn = com if com is not None else self.client.getBasePositionAndOrientation(body)
        pos, orn = self.client.multiplyTransforms(com_pos, com_orn, *self.frame_in_com[body])
        return np.array(pos), self._continuous(body, -1, to_wxyz(orn))

    def _continuous(self, body: int, link: int, quat: np.ndarray) -> np.ndarray:
        last = self.last_quat.get((body, link))
        if last is not None and float(np.dot(last, quat)) < 0.0:
            quat = -quat
        self.last_quat[(body, link)] = quat
        return quat

    def load(self, path: str, pos: tuple, quat_wxyz: tuple, **kwargs) -> int:
        """loadURDF with the base link frame at `pos`/`quat_wxyz`; remembers where that frame is in the COM frame."""
        c = self.client
        body = c.loadURDF(path, pos, to_xyzw(quat_wxyz), flags=URDF_FLAGS, **kwargs)
        com_pos, com_orn = c.getBasePositionAndOrientation(body)
        inv_pos, inv_orn = c.invertTransform(com_pos, com_orn)
        self.frame_in_com[body] = c.multiplyTransforms(inv_pos, inv_orn, pos, to_xyzw(quat_wxyz))
        self.last_quat[(body, -1)] = np.asarray(quat_wxyz, dtype=float)
        return body


def build_world(layout: WorldLayout, timestep: float) -> BulletWorld:
    """The PyBullet world of `layout`, in a new DIRECT client, stepped at `timestep` s."""
    if layout.mode not in MODES:
        raise UnknownNameError("mode", layout.mode, MODES)
    with _quiet_stdout():  # Bullet's C code prints "argv[0]=" on every connect
        c = Client(connection_mode=pb.DIRECT)
    c.setPhysicsEngineParameter(fixedTimeStep=timestep, numSubSteps=0, numSolverIterations=SOLVER_ITERATIONS, deterministicOverlappingPairs=1)
    c.setGravity(0.0, 0.0, 0.0)
    tmp = tempfile.TemporaryDirectory(prefix="dexcopilot_bullet_")
    _add_table(c, layout)
    hand = hand_spec(layout.hand)
    world = BulletWorld(c, layout.mode, -1, {}, {}, [], [], tmp=tmp)
    if layout.mode == "handheld":
        robot = world.load(_write(tmp, "hand.urdf", hand_urdf(hand)), layout.hand_pose[:3], layout.hand_pose[3:])
    else:
        path = _write(tmp, "arm.urdf", arm_urdf(hand, FLANGE_TO_HAND_QUAT))
        robot = world.load(path, ARM_BASE_POS, quat_from_axis_angle((0, 0, 1), ARM_BASE_YAW), useFixedBase=True)
    world.robot, links, joints = robot, world.links, world.joints
    links[c.getBodyInfo(robot)[0].decode()] = -1
    for j in range(c.getNumJoints(robot)):
        info = c.getJointInfo(robot, j)
        links[info[12].decode()] = j
        joints[info[1].decode()] = j
        c.changeDynamics(robot, j, lateralFriction=ROBOT_TABLE_FRICTION, spinningFriction=0.0, rollingFriction=0.0,
                         linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)  # fmt: skip
    c.changeDynamics(robot, -1, lateralFriction=ROBOT_TABLE_FRICTION, linearDamping=0.0, angularDamping=0.0,
                     activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING)  # fmt: skip
    movable = [j for j in range(c.getNumJoints(robot)) if c.getJointInfo(robot, j)[2] == pb.JOINT_REVOLUTE]
    c.setJointMotorControlArray(robot, movable, pb.VELOCITY_CONTROL, forces=[0.0] * len(movable))  # free joints: the servos are ours
    if layout.mode == "arm":
        for name, q in zip(UR.JOINT_NAMES, layout.arm_q):
            c.resetJointState(robot, joints[name], q)
    for k, obj in enumerate(layout.objects):
        path = _write(tmp, f"object{k}.urdf", object_urdf(obj.row))
        body = world.load(path, obj.pos, obj.quat, useMaximalCoordinates=True)
        c.changeDynamics(body, -1, lateralFriction=float(obj.row["friction"]) / ROBOT_TABLE_FRICTION, linearDamping=0.0, angularDamping=0.0,
                         spinningFriction=OBJECT_CONTACT["friction_torsional"] / ROBOT_TABLE_FRICTION,
                         rollingFriction=0.0,
                         activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING)  # fmt: skip
        world.objects.append(body)
        world.object_mass.append(float(obj.row["mass_kg"]))
    return world


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """File descriptor 1 to /dev/null for the block (C-level prints bypass sys.stdout)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _write(tmp: tempfile.TemporaryDirectory, name: str, text: str) -> str:
    path = Path(tmp.name) / name
    path.write_text(text)
    return str(path)


def _add_table(c: BulletClient, layout: WorldLayout) -> None:
    """The table top collides as an infinite plane at z = 0 (as MuJoCo's plane); the box is what cameras see."""
    centre = (WORKSPACE_CENTER[0] - 0.05, 0.0)
    plane = c.createCollisionShape(pb.GEOM_PLANE)
    look = c.createVisualShape(pb.GEOM_BOX, halfExtents=TABLE_HALF, rgbaColor=(0.62, 0.5, 0.38, 1), visualFramePosition=(0, 0, -TABLE_HALF[2] - 0.0005))
    table = c.createMultiBody(0.0, plane, look, basePosition=(*centre, 0.0))
    rolling = TABLE_FRICTION[2] * ROBOT_TABLE_FRICTION / float(layout.objects[0].row["friction"]) if layout.objects else 0.0
    c.changeDynamics(table, -1, lateralFriction=ROBOT_TABLE_FRICTION, rollingFriction=rolling, spinningFriction=0.0)
    if layout.target_region is not None:
        x, y, h = layout.target_region
        region = c.createVisualShape(pb.GEOM_BOX, halfExtents=(h, h, 0.0005), rgbaColor=(0.2, 0.8, 0.3, 0.35))
        c.createMultiBody(0.0, -1, region, basePosition=(x, y, 0.0005))

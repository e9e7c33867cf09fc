"""The MuJoCo actuation, rebuilt on PyBullet joint torques, applied every physics step.

MuJoCo position actuators are springs: tau = clip(kp (ctrl - q) - kv qdot, +-forcerange), plus the
joint's passive damping. PyBullet's POSITION_CONTROL is a stiff velocity constraint that would
squeeze at full force the moment a target passes contact, so the same springs are applied here as
TORQUE_CONTROL (explicit; the armature, as link inertia, keeps the damping stable at 480 Hz).
Coupled joints (coupled6's linkages) are PyBullet gear constraints, MuJoCo's joint equalities.
The handheld operator's weld is a spring-damper on the hand base with the stiffness MuJoCo's soft
weld (solref 0.005, solimp 0.95-0.99 on a mocap body) shows along each hand axis, integrated
implicitly (SoftWeld); a rigid constraint would let a thumb that touches the table stop the hand,
where MuJoCo's weld gives way (docs/crosssim.md).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pybullet as pb

from pipeline.crosssim.weld import (
    WELD_DAMPING_RATIO,
    WeldReference,
    cross,
    quat_conj,
    quat_mul,
    rotate,
    rotate_back,
    rotation_matrix,
    rotation_vector,
    weld_stiffness,
)  # fmt: skip
from pipeline.crosssim.world import GRAVITY, BulletWorld, to_wxyz
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import PREFIX
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.physics import matrix_from_quat

COUPLING_MAX_FORCE = 50.0  # N m, far above the servos' effort limits
COUPLING_ERP = 0.2  # per step drift correction of the gear constraint (Bullet's default erp)


class Servos:
    """Position servos on named joints plus passive damping on every movable joint of the robot."""

    def __init__(self, world: BulletWorld, joints: Sequence[str], kp: Sequence[float], kv: Sequence[float],
                 max_torque: Sequence[float], damping: dict[str, float]) -> None:  # fmt: skip
        self.world = world
        c = world.client
        self.all = [j for j in range(c.getNumJoints(world.robot)) if c.getJointInfo(world.robot, j)[2] == pb.JOINT_REVOLUTE]
        name_of = {j: n for n, j in world.joints.items()}
        self.damping = np.array([damping[name_of[j]] for j in self.all])
        pos = {j: k for k, j in enumerate(self.all)}
        self.index = np.array([pos[world.joints[n]] for n in joints])  # actuated joints within self.all
        self.kp, self.kv, self.limit = (np.asarray(v, dtype=float) for v in (kp, kv, max_torque))
        self.target = np.zeros(len(joints))
        self.force = np.zeros(len(joints))  # the actuator forces of the last step (MuJoCo's actuator_force)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot) of every movable joint, in self.all order."""
        s = self.world.client.getJointStates(self.world.robot, self.all)
        return np.array([x[0] for x in s]), np.array([x[1] for x in s])

    def apply(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Set this step's torques from the joint state (q, qd) of every movable joint."""
        i = self.index
        self.force = np.clip(self.kp * (self.target - q[i]) - self.kv * qd[i], -self.limit, self.limit)
        tau = -self.damping * qd
        tau[i] += self.force
        self.world.client.setJointMotorControlArray(self.world.robot, self.all, pb.TORQUE_CONTROL, forces=tau.tolist())


def robot_servos(world: BulletWorld, hand: HandSpec) -> Servos:
    """The hand's servos (kv = 0) and, in arm mode, the UR3e's (kp, kv), in actuator order: hand first."""
    joints = [PREFIX + a.joint for a in hand.actuators]
    kp, kv, limit = [a.kp for a in hand.actuators], [0.0] * hand.n_actuators, [a.max_torque for a in hand.actuators]
    damping = {n: hand.joint_damping for n in world.joints if n.startswith(PREFIX)}
    if world.mode == "arm":
        joints += list(UR.JOINT_NAMES)
        kp, kv, limit = kp + list(UR.SERVO_KP), kv + list(UR.SERVO_KV), limit + list(UR.JOINT_TORQUE_LIMIT)
        damping |= {n: UR.JOINT_DAMPING for n in UR.JOINT_NAMES}
    return Servos(world, joints, kp, kv, limit, damping)


def add_couplings(world: BulletWorld, hand: HandSpec) -> list[int]:
    """One gear constraint per CouplingSpec: q_follower = ratio * q_leader."""
    c = world.client
    out = []
    for cp in hand.couplings:
        follower, leader = world.joints[PREFIX + cp.follower], world.joints[PREFIX + cp.leader]
        # Bullet's gear row: q_follower + gearRatio * q_leader = 0
        cid = c.createConstraint(world.robot, follower, world.robot, leader, pb.JOINT_GEAR, (1, 0, 0), (0, 0, 0), (0, 0, 0))
        c.changeConstraint(cid, gearRatio=-cp.ratio, maxForce=COUPLING_MAX_FORCE, erp=COUPLING_ERP)
        out.append(cid)
    return out


def apply_object_gravity(world: BulletWorld, loads: Sequence[float] | None = None) -> None:
    """Each object's weight at its centre of mass; `loads` (N, one per object) pull down on top of it."""
    c = world.client
    for k, (body, mass) in enumerate(zip(world.objects, world.object_mass)):
        pull = mass * GRAVITY + (loads[k] if loads is not None else 0.0)
        com = c.getBasePositionAndOrientation(body)[0]
        c.applyExternalForce(body, -1, (0.0, 0.0, -pull), com, pb.WORLD_FRAME)


class SoftWeld:
    """The operator's grip on the hand (handheld mode): pulls the hand base to `target` with MuJoCo's
    weld stiffness along each hand axis (pipeline/crosssim/weld.py measures it), as a wrench at the
    base link's centre of mass.

    The spring is integrated implicitly (backward Euler in the wrench). An explicit spring-damper on
    the hand base is unstable: at the physics rate the fingers' hinges decouple them from the palm,
    and the palm alone (0.45 kg, ~5e-4 kg m^2) is light for MuJoCo's stiffness (414 N m/rad), so the
    hand drifted centimetres from its target and its joints ran away within a second of a reset.
    Here W = K e' - B v', with v' = v + dt M^-1 W and e' = e - dt v', M the base link's own inertia
    (mass, and its inertia tensor in hand axes): a lower bound on what the articulated hand presents
    to a wrench on its base, so the step is stable whatever the fingers do. The applied wrench is
    W = S e - D v with S = (I + dt (B + dt K) M^-1)^-1 K; K is chosen so that S, the static
    stiffness, is MuJoCo's, capped at MAX_STEP_STIFFNESS x M / dt^2: the palm normal (MuJoCo: 1.5e6
    N/m) is held at ~8e4 N/m (0.25 mm at 20 N), rotation at 60-125 N m/rad (MuJoCo: ~414).

    The spring pulls towards `reference` (weld.WeldReference), not towards `target` itself: MuJoCo's
    hand approaches a target that jumps at the control rate along the weld's reference acceleration,
    critically damped over a few milliseconds, where a spring this stiff jumps there in one physics
    step and rings (3.9x MuJoCo's peak acceleration, 1.3 mm past the target on a 4 mm step); that
    shaking slid cans 2-3 cm out of grips during the scripted lift. Damping acts on the velocity
    relative to the reference's.
    """

    MAX_STEP_STIFFNESS = 0.8  # of M / dt^2: the stiffest static spring one backward-Euler step carries

    def __init__(self, world: BulletWorld, hand: str, target: np.ndarray) -> None:
        self.world, self.target = world, np.asarray(target, dtype=float)
        c, body = world.client, world.robot
        k_lin, k_rot = weld_stiffness(hand)
        dt = c.getPhysicsEngineParameters()["fixedTimeStep"]
        m, inertia_diag = c.getDynamicsInfo(body, -1)[0], c.getDynamicsInfo(body, -1)[2]
        com_pos, com_orn = c.invertTransform(*world.frame_in_com[body])  # the COM frame in the hand frame
        Rc = matrix_from_quat(to_wxyz(com_orn))
        self.com_in_hand = tuple(float(v) for v in com_pos)
        M = np.zeros((6, 6))
        M[:3, :3], M[3:, 3:] = m * np.eye(3), Rc @ np.diag(inertia_diag) @ Rc.T
        Minv = np.linalg.inv(M)
        # damping from the whole hand (the low-frequency mode MuJoCo's weld rings at)
        mass = sum(c.getDynamicsInfo(body, j)[0] for j in range(-1, c.getNumJoints(body)))
        origin = c.getBasePositionAndOrientation(body)[0]
        rot_inertia = np.diag(M[3:, 3:]).max() + sum(
            c.getDynamicsInfo(body, j)[0] * float(np.sum((np.array(c.getLinkState(body, j)[0]) - origin) ** 2)) for j in range(c.getNumJoints(body))
        )
        want = np.minimum(np.concatenate([k_lin, k_rot]), self.MAX_STEP_STIFFNESS / np.diag(Minv) / dt**2)
        W, B = np.diag(want), np.diag(2 * WELD_DAMPING_RATIO * np.sqrt(want * np.repeat([mass, rot_inertia], 3)))
        # (I + dt (B + dt K) M^-1)^-1 K = W  <=>  K = (W + dt B M^-1 W) (I - dt^2 M^-1 W)^-1
        K = (W + dt * B @ Minv @ W) @ np.linalg.inv(np.eye(6) - dt**2 * Minv @ W)
        gain = np.linalg.inv(np.eye(6) + dt * (B + dt * K) @ Minv)
        # the rows of S and D as floats: the per-step wrench runs on them
        self.S, self.D = tuple((gain @ K).tolist()), tuple((gain @ (B + dt * K)).tolist())
        self.static_stiffness = want  # N/m, N m/rad along hand x, y, z (force, torque)
        self.reference = WeldReference(hand, self.target, dt)  # what the spring pulls towards

    @property
    def target(self) -> np.ndarray:
        """The hand base's pose target (7,: position, quaternion w-x-y-z), set at the control rate."""
        return self._target

    @target.setter
    def target(self, pose: np.ndarray) -> None:
        self._target = np.asarray(pose, dtype=float)
        self._target_floats = tuple(self._target.tolist())

    def apply(self) -> None:
        """This physics step's wrench on the hand base. Every physics step (480 Hz), on Python floats:
        3- and 6-vectors run several times faster than as numpy arrays (docs/dag_budget.md)."""
        w, c = self.world, self.world.client
        ref = self.reference
        ref.step(self._target_floats)
        com_pose = c.getBasePositionAndOrientation(w.robot)
        com = com_pose[0]
        quat = tuple(w.base_frame(w.robot, com_pose)[1].tolist())
        R = rotation_matrix(quat)
        lin, ang = c.getBaseVelocity(w.robot)  # of the COM
        arm = rotate(rotation_matrix(ref.quat), self.com_in_hand)
        goal = (ref.pos[0] + arm[0], ref.pos[1] + arm[1], ref.pos[2] + arm[2])  # where the COM belongs
        spin = cross(ref.omega, arm)
        goal_vel = (ref.vel[0] + spin[0], ref.vel[1] + spin[1], ref.vel[2] + spin[2])
        rot = rotation_vector(quat_mul(ref.quat, quat_conj(quat)))
        e = (*rotate_back(R, (goal[0] - com[0], goal[1] - com[1], goal[2] - com[2])), *rotate_back(R, rot))
        om = ref.omega
        v = (*rotate_back(R, (lin[0] - goal_vel[0], lin[1] - goal_vel[1], lin[2] - goal_vel[2])),
             *rotate_back(R, (ang[0] - om[0], ang[1] - om[1], ang[2] - om[2])))  # fmt: skip
        wrench = [_dot6(srow, e) - _dot6(drow, v) for srow, drow in zip(self.S, self.D)]  # hand frame, at the COM
        c.applyExternalForce(w.robot, -1, rotate(R, (wrench[0], wrench[1], wrench[2])), com, pb.WORLD_FRAME)
        c.applyExternalTorque(w.robot, -1, rotate(R, (wrench[3], wrench[4], wrench[5])), pb.WORLD_FRAME)


def _dot6(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]

"""The UR3e arm built from its DH parameters with primitive geoms, and its forward kinematics."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from pipeline.sim import ur3e_constants as C
from pipeline.sim.physics import ROBOT_COLLISION, quat_from_axis_angle

# The base and the first link sit on the table mount; they never collide (they would with the table).
MOUNT_COLLISION = dict(contype=0, conaffinity=0)


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """(4, 4) standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def forward_kinematics(q: Sequence[float]) -> np.ndarray:
    """(4, 4) flange pose in the arm base frame from the six joint angles (rad)."""
    T = np.eye(4)
    for i in range(6):
        T = T @ dh_transform(q[i], C.DH_D[i], C.DH_A[i], C.DH_ALPHA[i])
    return T


def add_ur3e(spec: mujoco.MjSpec, pos: Sequence[float], yaw: float = 0.0) -> mujoco.MjsBody:
    """Add the arm to `spec.worldbody` at `pos`; returns the link-6 body (flange site inside).

    Body i carries joint i about its local z; child body i+1 sits at (a_i, 0, d_i) rotated by
    Rx(alpha_i), so the compiled model's flange frame is the DH frame 6 by construction.
    """
    base = spec.worldbody.add_body(name=C.BASE_BODY, pos=list(pos), quat=quat_from_axis_angle((0, 0, 1), yaw))
    base.add_geom(
        name=C.PREFIX + "base_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.064, 0.045, 0],
        pos=[0, 0, 0.045],
        rgba=[0.55, 0.58, 0.62, 1],
        mass=2.0,
        **MOUNT_COLLISION,
    )
    parent = base
    for i in range(6):
        if i == 0:
            body_pos, body_quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
        else:
            body_pos = [C.DH_A[i - 1], 0.0, C.DH_D[i - 1]]
            body_quat = quat_from_axis_angle((1, 0, 0), C.DH_ALPHA[i - 1])
        body = parent.add_body(name=C.LINK_BODIES[i], pos=body_pos, quat=body_quat)
        body.gravcomp = 1.0
        body.add_joint(
            name=C.JOINT_NAMES[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[-C.JOINT_LIMIT, C.JOINT_LIMIT],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=C.JOINT_ARMATURE,
            damping=C.JOINT_DAMPING,
            actgravcomp=False,
        )
        # The link's own offset to the next frame, drawn as a capsule (plus a joint housing).
        end = np.array([C.DH_A[i], 0.0, C.DH_D[i]])
        r = C.LINK_RADIUS[i]
        body.add_geom(
            name=f"{C.PREFIX}housing{i + 1}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[r, r * 0.9, 0],
            rgba=[0.25, 0.45, 0.75, 1] if i % 2 else [0.75, 0.77, 0.8, 1],
            mass=C.LINK_MASS[i] * (0.4 if np.linalg.norm(end) > 1e-6 else 1.0),
            **(MOUNT_COLLISION if i == 0 else ROBOT_COLLISION),
        )
        if np.linalg.norm(end) > 1e-6:
            body.add_geom(
                name=f"{C.PREFIX}link{i + 1}_geom",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, *end],
                size=[r * 0.8, 0, 0],
                rgba=[0.75, 0.77, 0.8, 1],
                mass=C.LINK_MASS[i] * 0.6,
                **(MOUNT_COLLISION if i == 0 else ROBOT_COLLISION),
            )
        parent = body
    parent.add_site(name=C.FLANGE_SITE, pos=[0, 0, C.DH_D[5]], size=[0.005, 0, 0])
    for i in range(6):
        act = spec.add_actuator(
            name=C.ACTUATOR_NAMES[i],
            target=C.JOINT_NAMES[i],
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
        )
        act.set_to_position(kp=C.SERVO_KP[i], kv=C.SERVO_KV[i])
        act.forcerange = [-C.JOINT_TORQUE_LIMIT[i], C.JOINT_TORQUE_LIMIT[i]]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-C.JOINT_LIMIT, C.JOINT_LIMIT]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return parent


def flange_site_pose(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(4, 4) world pose of the flange site."""
    sid = model.site(C.FLANGE_SITE).id
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[sid].reshape(3, 3)
    T[:3, 3] = data.site_xpos[sid]
    return T

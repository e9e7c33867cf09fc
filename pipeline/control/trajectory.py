"""Trajectory helpers: minimum-jerk timing, quaternion slerp, (7,) pose <-> 4x4 transform algebra, and
pose differences as [position, rotation vector] (world frame).

Poses are (7,) [x, y, z, qw, qx, qy, qz] (MuJoCo's quaternion order); transforms are 4x4 homogeneous.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.sim.physics import matrix_from_quat, quat_from_matrix


def minimum_jerk(t: float) -> float:
    """Position profile s(t) in [0, 1] of a minimum-jerk reach for normalised time t in [0, 1]."""
    t = min(max(t, 0.0), 1.0)
    return 10 * t**3 - 15 * t**4 + 6 * t**5


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """(4,) unit quaternion [w, x, y, z] a fraction `s` of the way from q0 to q1 along the shorter arc."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    dot = float(q0 @ q1)
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:  # nearly equal: linear blend is exact enough and avoids dividing by sin(0)
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(dot)
    return (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)


def to_matrix(pose: np.ndarray) -> np.ndarray:
    """(7,) pose -> (4, 4) homogeneous transform."""
    T = np.eye(4)
    T[:3, :3] = matrix_from_quat(np.asarray(pose[3:], dtype=float))
    T[:3, 3] = pose[:3]
    return T


def to_pose(T: np.ndarray) -> np.ndarray:
    """(4, 4) homogeneous transform -> (7,) pose with qw >= 0."""
    q = quat_from_matrix(T[:3, :3])
    q = q if q[0] >= 0 else -q
    return np.concatenate([T[:3, 3], q])


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a (4, 4) rigid transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def rotvec_from_quat(q: np.ndarray) -> np.ndarray:
    """(3,) rotation vector (axis * angle, angle in [0, pi]) of unit quaternion (4,) [w, x, y, z]."""
    q = np.asarray(q, dtype=float)
    q = q if q[0] >= 0 else -q
    out = np.zeros(3)
    mujoco.mju_quat2Vel(out, q, 1.0)
    return out


def quat_from_rotvec(v: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion of rotation vector (3,)."""
    v = np.asarray(v, dtype=float)
    angle = float(np.linalg.norm(v))
    q = np.zeros(4)
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    mujoco.mju_axisAngle2Quat(q, v / angle, angle)
    return q


def _conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def pose_delta(pose: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(6,) `target` relative to `pose`, world frame: [p_target - p, rotvec(q_target q^-1)]."""
    pose, target = np.asarray(pose, dtype=float), np.asarray(target, dtype=float)
    dq = np.zeros(4)
    mujoco.mju_mulQuat(dq, target[3:] / np.linalg.norm(target[3:]), _conj(pose[3:] / np.linalg.norm(pose[3:])))
    return np.concatenate([target[:3] - pose[:3], rotvec_from_quat(dq)])


def apply_delta(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """(7,) the pose `delta` (6,) moves `pose` to: the inverse of `pose_delta`."""
    pose, delta = np.asarray(pose, dtype=float), np.asarray(delta, dtype=float)
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, quat_from_rotvec(delta[3:]), pose[3:] / np.linalg.norm(pose[3:]))
    return np.concatenate([pose[:3] + delta[:3], q / np.linalg.norm(q)])

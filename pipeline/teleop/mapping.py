"""Relative motion mapping from a VR controller to the robot hand: T_robot,t = T_robot,0 (T_VR,0^-1 T_VR,t).

On engage (the clutch button pressed) the mapping records the controller pose T_VR,0 and the robot
hand pose T_robot,0; while engaged the controller's motion relative to its anchor, expressed in the
anchor's own frame, is applied to the robot's anchor. Releasing the clutch holds the last target;
engaging again re-anchors both, so the operator can reposition their hand without moving the robot
(clutching, as with a computer mouse lifted off the desk). On top of the paper's formula the target
is clamped to a workspace box and rate-limited in translation and rotation, so a jump of the input
(a tracking glitch, a re-anchor) never becomes a jump of the arm.

Poses are (7,) [x, y, z, qw, qx, qy, qz]; 4x4 homogeneous transforms inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.config import TeleopConfig
from pipeline.control.trajectory import inverse, to_matrix, to_pose


def relative_motion_mapping(T_robot_0: np.ndarray, T_vr_0: np.ndarray, T_vr_t: np.ndarray) -> np.ndarray:
    """The paper's mapping, as 4x4 transforms: T_robot,t = T_robot,0 (T_VR,0^-1 T_VR,t)."""
    return T_robot_0 @ (inverse(T_vr_0) @ T_vr_t)


def _rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def _limit_rotation(R_from: np.ndarray, R_to: np.ndarray, max_angle: float) -> np.ndarray:
    """Rotate from R_from toward R_to by at most max_angle (rad) about the relative axis."""
    R_rel = R_from.T @ R_to
    angle = _rotation_angle(R_rel)
    if angle <= max_angle or angle < 1e-12:
        return R_to
    # axis of R_rel (angle in (0, pi]); near pi use the largest diagonal column
    if np.pi - angle > 1e-6:
        axis = np.array([R_rel[2, 1] - R_rel[1, 2], R_rel[0, 2] - R_rel[2, 0], R_rel[1, 0] - R_rel[0, 1]]) / (2 * np.sin(angle))
    else:
        i = int(np.argmax(np.diag(R_rel)))
        axis = (R_rel[:, i] + np.eye(3)[i]) / np.linalg.norm(R_rel[:, i] + np.eye(3)[i])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    step = np.eye(3) + np.sin(max_angle) * K + (1 - np.cos(max_angle)) * K @ K
    return R_from @ step


@dataclass(frozen=True)
class MappingLimits:
    """Safety envelope on the mapped target (from params.yaml `teleop`: `MappingLimits.from_config`)."""

    workspace_lo: tuple[float, float, float]  # m, world box the hand target stays in
    workspace_hi: tuple[float, float, float]
    max_speed_m_s: float  # end-effector translation speed limit
    max_angular_speed_rad_s: float

    @classmethod
    def from_config(cls, cfg: TeleopConfig) -> MappingLimits:
        return cls(cfg.workspace_lo, cfg.workspace_hi, cfg.max_speed_m_s, cfg.max_angular_speed_rad_s)


class RelativeMotionMapping:
    """Clutched relative motion mapping with workspace bounds and end-effector speed limits.

    Call `update(vr_pose, engage, robot_pose)` once per input sample (every `dt` s); it returns the
    hand target pose to send to the IK, or None before the first engage (nothing to hold yet).
    """

    def __init__(self, limits: MappingLimits, dt: float) -> None:
        self.limits, self.dt = limits, dt
        self.engaged = False
        self.anchors = 0  # how many times the mapping has (re-)anchored
        self._T_vr_0: np.ndarray | None = None
        self._T_robot_0: np.ndarray | None = None
        self._target: np.ndarray | None = None  # (4, 4) last commanded target

    @property
    def target(self) -> np.ndarray | None:
        """(7,) last commanded target pose, or None before the first engage."""
        return None if self._target is None else to_pose(self._target)

    def engage(self, vr_pose: np.ndarray, robot_pose: np.ndarray) -> None:
        """Anchor: T_VR,0 <- the controller now, T_robot,0 <- the robot hand now."""
        self._T_vr_0 = to_matrix(vr_pose)
        self._T_robot_0 = to_matrix(robot_pose)
        if self._target is None:
            self._target = self._T_robot_0.copy()
        self.engaged = True
        self.anchors += 1

    def release(self) -> None:
        """Clutch out: the target holds where it is until the next engage re-anchors."""
        self.engaged = False

    def reset(self) -> None:
        """Forget the held target and the clutch: the next engage starts from where the robot is then
        (after someone else, a policy, has moved the arm)."""
        self.engaged = False
        self._target = None

    def update(self, vr_pose: np.ndarray | None, engage: bool, robot_pose: np.ndarray) -> np.ndarray | None:
        """One input sample -> (7,) hand target pose (or None). `vr_pose` None (a stale stream) releases."""
        if vr_pose is None or not engage:
            self.release()
            return self.target
        if not self.engaged:
            self.engage(vr_pose, robot_pose)
        assert self._T_robot_0 is not None and self._T_vr_0 is not None and self._target is not None
        want = relative_motion_mapping(self._T_robot_0, self._T_vr_0, to_matrix(vr_pose))
        self._target = self._limit(self._target, want)
        return self.target

    def _limit(self, T_from: np.ndarray, T_to: np.ndarray) -> np.ndarray:
        lim = self.limits
        p = np.clip(T_to[:3, 3], lim.workspace_lo, lim.workspace_hi)
        step = p - T_from[:3, 3]
        max_step = lim.max_speed_m_s * self.dt
        norm = float(np.linalg.norm(step))
        if norm > max_step:
            p = T_from[:3, 3] + step * (max_step / norm)
        out = np.eye(4)
        out[:3, :3] = _limit_rotation(T_from[:3, :3], T_to[:3, :3], lim.max_angular_speed_rad_s * self.dt)
        out[:3, 3] = p
        return out

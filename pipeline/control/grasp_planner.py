"""Scripted top-down pre-grasp for the handheld hand: palm over the object, fingers across its
narrow side, thumb on the near face. Used by the grasp physics check and as a reference grasp."""

from __future__ import annotations

import numpy as np

from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.physics import matrix_from_quat, quat_from_matrix

PALM_GAP_M = 0.005  # palm surface above the object's top
THUMB_CLEARANCE_M = 0.05  # lowest palm height that keeps the open thumb off the table
THUMB_LAG = 0.3  # the thumb closes this fraction of the synergy behind the fingers
FINGER_CLEARANCE_M = -0.004  # far face of the object vs the finger roots (< 0: slightly under them)
ROUND_TOLERANCE_M = 0.003  # footprint extents this close: the object looks the same at every yaw
UPRIGHT_COS = 0.95  # its body z this close to the world vertical


def palm_down_rotation(finger_dir: np.ndarray) -> np.ndarray:
    """(3, 3) hand orientation: palmar side (+y) down, fingers (+z) along horizontal `finger_dir`."""
    z = np.array([finger_dir[0], finger_dir[1], 0.0])
    z /= np.linalg.norm(z)
    y = np.array([0.0, 0.0, -1.0])
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def finger_roots_z(hand: HandSpec) -> float:
    """Hand-frame z (along the fingers) of the palmar surface at the finger roots: the proximal
    phalanges' lowest base minus their radius. Top-down grasps put objects just inside it."""
    root_z = min(f.base_pos[2] for f in hand.fingers if f.name != "thumb")
    return root_z - max(f.segments[0].radius for f in hand.fingers)


def round_footprint(object_pose: np.ndarray, size_xyz: tuple[float, float, float]) -> bool:
    """Whether the object's outline seen from above is the same at every yaw (an upright can, bottle or
    cup, a ball): then its yaw is invisible, and so must be the grasp's."""
    sx, sy, _ = size_xyz
    return abs(sx - sy) <= ROUND_TOLERANCE_M and float(matrix_from_quat(object_pose[3:])[2, 2]) >= UPRIGHT_COS


def top_down_pregrasp(
    hand: HandSpec, object_pose: np.ndarray, size_xyz: tuple[float, float, float], finger_hint: np.ndarray | None = None,
    round_along_hint: bool = False,
) -> np.ndarray:  # fmt: skip
    """(7,) hand base pose [pos, quat] over an object at `object_pose` (bounding-box centre, quat).

    The fingers point along the object's narrower horizontal axis so the thumb and fingers oppose
    across its grasp width; the object sits under the palm just inside the finger roots. With
    `finger_hint` (a world direction) the fingers point the way of the hint along that axis (an arm
    reaches with its fingers pointing away from its base). `round_along_hint`: for an object with a
    round footprint (`round_footprint`) the fingers point along the hint itself, not along a body axis
    of the object that no camera can see.
    """
    R_obj = matrix_from_quat(object_pose[3:])
    sx, sy, sz = size_xyz
    axis = R_obj[:, 0] if sx <= sy else R_obj[:, 1]
    if abs(axis[2]) > 0.9:  # tipped over: use whichever body axis is most horizontal
        axis = min((R_obj[:, i] for i in range(3)), key=lambda a: abs(a[2]))
    if round_along_hint and finger_hint is not None and round_footprint(object_pose, size_xyz):
        axis = np.asarray(finger_hint, dtype=float)
    axis = np.array([axis[0], axis[1], 0.0]) / np.linalg.norm(axis[:2])
    if finger_hint is not None and float(axis[:2] @ np.asarray(finger_hint)[:2]) < 0:
        axis = -axis
    width = float(np.abs(axis @ R_obj) @ np.array(size_xyz))  # bounding-box extent along the grasp axis
    half_world = np.abs(R_obj) @ (0.5 * np.array(size_xyz))
    R = palm_down_rotation(axis)
    grasp_z = finger_roots_z(hand) - FINGER_CLEARANCE_M - width / 2  # object centre along hand z
    top = float(object_pose[2] + half_world[2])
    palm_half_thickness = hand.palm_half_size[1]
    palm_height = max(top + PALM_GAP_M, THUMB_CLEARANCE_M)
    centre = np.array([object_pose[0], object_pose[1], palm_height + palm_half_thickness])
    pos = centre - R[:, 2] * grasp_z
    return np.concatenate([pos, quat_from_matrix(R)])


def closing_synergy(hand: HandSpec, alpha: float, thumb_lag: float = THUMB_LAG) -> np.ndarray:
    """(n_act,) joint targets along the open -> closed power-grasp synergy, alpha in [0, 1].

    The fingers lead and the thumb follows `thumb_lag` of the way behind, so the fingers wrap the
    object's far side before the thumb pushes it into them.
    """
    a = float(np.clip(alpha, 0.0, 1.0))
    fingers = min(1.0, a / (1.0 - thumb_lag)) if thumb_lag < 1 else a
    thumb = max(0.0, (a - thumb_lag) / (1.0 - thumb_lag)) if thumb_lag < 1 else a
    out = []
    for x in hand.actuators:
        b = thumb if x.joint.startswith("thumb") else fingers
        out.append((1 - b) * hand.open_pose[x.name] + b * hand.closed_pose[x.name])
    return np.array(out)

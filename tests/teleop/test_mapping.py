"""Relative motion mapping: the paper's formula, clutching, workspace bounds and speed limits."""

import numpy as np
import pytest

from pipeline.sim.physics import quat_from_axis_angle, quat_mul
from pipeline.teleop.mapping import MappingLimits, RelativeMotionMapping, relative_motion_mapping, to_matrix, to_pose

ROBOT_0 = np.array([0.05, 0.02, 0.20, *quat_from_axis_angle((0, 1, 0), np.pi / 2)])
VR_0 = np.array([1.0, -2.0, 1.3, *quat_from_axis_angle((1, 1, 0), 0.7)])
UNLIMITED = MappingLimits(workspace_lo=(-9, -9, -9), workspace_hi=(9, 9, 9), max_speed_m_s=1e6, max_angular_speed_rad_s=1e6)


def _same(a, b, tol=1e-9):
    pa, pb = np.asarray(a), np.asarray(b)
    assert np.allclose(pa[:3], pb[:3], atol=tol)
    assert abs(abs(float(pa[3:] @ pb[3:])) - 1.0) < tol  # q and -q are the same rotation


def _local(pose, d=(0, 0, 0), axis=(0, 0, 1), angle=0.0):
    """`pose` moved by d and rotated about `axis`, both in its own frame."""
    T = to_matrix(pose) @ to_matrix(np.array([*d, *quat_from_axis_angle(axis, angle)]))
    return to_pose(T)


def _mapping(limits=UNLIMITED):
    m = RelativeMotionMapping(limits, dt=1 / 90)
    assert m.update(VR_0, True, ROBOT_0) is not None
    return m


def test_identity_the_robot_stays_at_its_anchor_while_the_controller_is_still():
    m = _mapping()
    _same(m.update(VR_0, True, ROBOT_0), ROBOT_0)


def test_pure_translation_in_the_controller_frame_moves_the_robot_in_its_own_frame():
    m = _mapping()
    target = m.update(_local(VR_0, d=(0.03, -0.01, 0.02)), True, ROBOT_0)
    _same(target, _local(ROBOT_0, d=(0.03, -0.01, 0.02)))
    world_step = target[:3] - ROBOT_0[:3]
    assert np.isclose(np.linalg.norm(world_step), np.linalg.norm([0.03, -0.01, 0.02]))


def test_pure_rotation_turns_the_robot_about_its_own_origin():
    m = _mapping()
    target = m.update(_local(VR_0, axis=(0, 0, 1), angle=0.4), True, ROBOT_0)
    assert np.allclose(target[:3], ROBOT_0[:3])
    _same(target, np.concatenate([ROBOT_0[:3], quat_mul(ROBOT_0[3:], quat_from_axis_angle((0, 0, 1), 0.4))]))


def test_formula_matches_the_paper():
    T = relative_motion_mapping(to_matrix(ROBOT_0), to_matrix(VR_0), to_matrix(VR_0))
    _same(to_pose(T), ROBOT_0)


def test_clutch_out_holds_and_re_engaging_re_anchors():
    m = _mapping()
    moved = m.update(_local(VR_0, d=(0.05, 0, 0)), True, ROBOT_0)
    # clutch out, bring the controller back to where it started: the robot holds
    held = m.update(VR_0, False, moved)
    _same(held, moved)
    assert not m.engaged
    # re-engage at the original controller pose and push again: the robot continues from `moved`
    again = m.update(_local(VR_0, d=(0.05, 0, 0)), True, moved)
    _same(again, moved)  # anchoring at this very sample: no jump
    further = m.update(_local(VR_0, d=(0.10, 0, 0)), True, moved)
    _same(further, _local(moved, d=(0.05, 0, 0)))
    assert m.anchors == 2


def test_a_stale_stream_releases_the_clutch():
    m = _mapping()
    m.update(_local(VR_0, d=(0.02, 0, 0)), True, ROBOT_0)
    target = m.target
    _same(m.update(None, True, ROBOT_0), target)
    assert not m.engaged


def test_nothing_to_hold_before_the_first_engage():
    m = RelativeMotionMapping(UNLIMITED, dt=1 / 90)
    assert m.update(VR_0, False, ROBOT_0) is None


def test_workspace_bounds_clamp_the_target():
    limits = MappingLimits(workspace_lo=(-0.1, -0.1, 0.05), workspace_hi=(0.1, 0.1, 0.3), max_speed_m_s=1e6, max_angular_speed_rad_s=1e6)
    m = _mapping(limits)
    target = m.update(_local(VR_0, d=(0, 0, 5.0)), True, ROBOT_0)
    assert np.all(target[:3] >= np.array(limits.workspace_lo) - 1e-12)
    assert np.all(target[:3] <= np.array(limits.workspace_hi) + 1e-12)


@pytest.mark.parametrize("jump", [(0.3, 0, 0), (0, 0, -0.3)])
def test_speed_limits_turn_a_jump_into_a_ramp(jump):
    limits = MappingLimits(workspace_lo=(-9, -9, -9), workspace_hi=(9, 9, 9), max_speed_m_s=0.45, max_angular_speed_rad_s=1.0)
    m = _mapping(limits)
    far = _local(VR_0, d=jump, axis=(1, 0, 0), angle=1.0)
    previous = m.target
    for _ in range(200):
        target = m.update(far, True, ROBOT_0)
        assert np.linalg.norm(target[:3] - previous[:3]) <= 0.45 / 90 + 1e-9
        angle = 2 * np.arccos(min(1.0, abs(float(target[3:] @ previous[3:]))))
        assert angle <= 1.0 / 90 + 1e-6
        previous = target
    _same(target, _local(ROBOT_0, d=jump, axis=(1, 0, 0), angle=1.0), tol=1e-6)

"""The scripted pre-grasp: fingers across the object's narrow side; for an object whose outline is the
same at every yaw (an upright can, a ball), fingers along the reach, whatever its invisible yaw."""

from __future__ import annotations

import numpy as np

from pipeline.control.grasp_planner import round_footprint, top_down_pregrasp
from pipeline.sim.hand import hand_spec
from pipeline.sim.physics import matrix_from_quat, quat_from_axis_angle

HAND = hand_spec("xhand")
REACH = np.array([1.0, 0.2, 0.0])  # from the arm's base to the object


def _fingers(pose: np.ndarray) -> np.ndarray:
    return matrix_from_quat(pose[3:])[:, 2]  # hand z: along the fingers


def _at(yaw: float) -> np.ndarray:
    return np.array([0.05, 0.1, 0.05, *quat_from_axis_angle((0, 0, 1), yaw)])


def test_a_round_object_is_grasped_along_the_reach_at_any_yaw():
    can = (0.065, 0.065, 0.11)
    directions = [_fingers(top_down_pregrasp(HAND, _at(yaw), can, REACH, round_along_hint=True)) for yaw in np.linspace(-3, 3, 13)]
    want = REACH / np.linalg.norm(REACH)
    for d in directions:
        np.testing.assert_allclose(d, want, atol=1e-9)
    free = {tuple(np.round(_fingers(top_down_pregrasp(HAND, _at(yaw), can, REACH)), 3)) for yaw in np.linspace(-3, 3, 13)}
    assert len(free) > 6  # without the option: the fingers follow the can's yaw, which no camera sees


def test_an_elongated_object_is_still_grasped_across_its_narrow_side():
    box = (0.11, 0.05, 0.1)
    pose = _at(0.7)
    assert not round_footprint(pose, box) and round_footprint(pose, (0.065, 0.066, 0.1))
    tipped = np.array([0, 0, 0.05, *quat_from_axis_angle((1, 0, 0), np.pi / 2)])
    assert not round_footprint(tipped, (0.065, 0.065, 0.11))  # a can on its side is not round from above
    a = top_down_pregrasp(HAND, pose, box, REACH, round_along_hint=True)
    np.testing.assert_allclose(a, top_down_pregrasp(HAND, pose, box, REACH))
    narrow = matrix_from_quat(pose[3:])[:, 1]
    assert abs(float(_fingers(a) @ narrow)) > 0.999

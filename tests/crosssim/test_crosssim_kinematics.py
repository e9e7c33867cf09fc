"""Parity (a): one joint configuration puts the flange, hand base and fingertips at the same poses in
MuJoCo and PyBullet (< 1 mm), for both hands, handheld and on the UR3e."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.crosssim.parity import bullet_frames, frame_errors, mujoco_frames, random_configuration
from pipeline.errors import UnknownNameError
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.arm import forward_kinematics
from pipeline.sim.physics import matrix_from_quat, quat_from_axis_angle
from pipeline.sim.world import ARM_BASE_POS, ARM_BASE_YAW

POSE = (0.05, 0.02, 0.3, 0.5, -0.5, 0.5, -0.5)
MAX_POS_M, MAX_ROT_RAD = 1e-3, np.radians(0.05)


@pytest.mark.parametrize("hand", ["xhand", "coupled6"])
@pytest.mark.parametrize("mode", ["handheld", "arm"])
def test_same_configuration_same_frames(hand: str, mode: str) -> None:
    r = np.random.default_rng(7)
    for _ in range(4):
        q = random_configuration(hand, r, mode)
        errors = frame_errors(mujoco_frames(mode, hand, q, POSE), bullet_frames(mode, hand, q, POSE))
        assert len(errors) == 5 + 1 + (mode == "arm")  # fingertips, hand base (and flange)
        for frame, (pos, rot) in errors.items():
            assert pos < MAX_POS_M and rot < MAX_ROT_RAD, f"{hand} {mode} {frame}: {pos * 1e3:.4f} mm, {np.degrees(rot):.4f} deg"


def test_bullet_flange_is_the_dh_flange() -> None:
    """An independent reference: the UR3e's published DH chain (arm.forward_kinematics)."""
    q = random_configuration("xhand", np.random.default_rng(3), "arm")
    pos, quat = bullet_frames("arm", "xhand", q, POSE)[UR.FLANGE_SITE]
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = matrix_from_quat(quat_from_axis_angle((0, 0, 1), ARM_BASE_YAW)), ARM_BASE_POS
    want = base @ forward_kinematics([q[n] for n in UR.JOINT_NAMES])
    np.testing.assert_allclose(pos, want[:3, 3], atol=1e-6)
    np.testing.assert_allclose(matrix_from_quat(quat), want[:3, :3], atol=1e-6)


def test_a_moved_finger_is_seen_as_an_error() -> None:
    """The comparison can fail: two different configurations differ by far more than the bar."""
    r = np.random.default_rng(0)
    q = random_configuration("xhand", r, "handheld")
    other = dict(q) | {"hand/index_mcp": q["hand/index_mcp"] + 0.3}
    errors = frame_errors(mujoco_frames("handheld", "xhand", q, POSE), bullet_frames("handheld", "xhand", other, POSE))
    assert errors["hand/index_tip"][0] > 5 * MAX_POS_M
    assert errors["hand/thumb_tip"][0] < MAX_POS_M


def test_unknown_joint_is_named() -> None:
    with pytest.raises(UnknownNameError, match="hand/index_abd"):
        bullet_frames("handheld", "coupled6", {"hand/index_abd": 0.1}, POSE)

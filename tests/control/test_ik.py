"""QP IK (mink) for the UR3e: reaches a palm-down pose, respects joint speed limits, degrades gracefully."""

import numpy as np

from pipeline.control.grasp_planner import palm_down_rotation
from pipeline.control.ik import ArmIK
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.physics import quat_from_matrix


def _target(pos, finger_dir=(1.0, 0.0, 0.0)):
    return np.concatenate([pos, quat_from_matrix(palm_down_rotation(np.array(finger_dir)))])


def test_reaches_a_workspace_pose_within_speed_limits():
    ik = ArmIK("xhand", 1 / 30)
    q = np.array(UR.HOME_Q)
    target = _target([0.05, 0.05, 0.15])
    limit = np.array(UR.JOINT_SPEED_LIMIT) / 30
    for _ in range(90):
        q_next = ik.solve(q, target)
        assert np.all(np.abs(q_next - q) <= limit * 1.001)
        q = q_next
    pos_err, rot_err = ik.error(q, target)
    assert pos_err < 1e-3 and rot_err < np.radians(0.5)


def test_unreachable_target_stays_finite_and_within_limits():
    ik = ArmIK("xhand", 1 / 30)
    q = np.array(UR.HOME_Q)
    far = _target([1.5, 0.0, 0.3])
    for _ in range(60):
        q = ik.solve(q, far)
    assert np.all(np.isfinite(q)) and np.all(np.abs(q) <= UR.JOINT_LIMIT + 1e-6)
    err_far, _ = ik.error(q, far)
    assert err_far > 0.5  # it gets as close as the arm allows, without blowing up


def test_workspace_solutions_keep_the_wrist_above_the_hand():
    """From the ready pose the posture task keeps the IK in the wrist-up branch, so top-down grasps
    never drag the wrist links through the objects on the table."""
    import mujoco

    ik = ArmIK("xhand", 1 / 90)
    d = mujoco.MjData(ik.model)
    for pos, finger in [((0.05, 0.0, 0.08), (1, 0, 0)), ((-0.03, -0.12, 0.07), (1, -0.5, 0)), ((0.12, 0.14, 0.09), (0.4, 1, 0))]:
        q = np.array(UR.HOME_Q)
        for _ in range(270):
            q = ik.solve(q, _target(pos, finger))
        assert ik.error(q, _target(pos, finger))[0] < 2e-3
        d.qpos[ik._arm_qadr] = q
        mujoco.mj_kinematics(ik.model, d)
        z = {i: d.xpos[ik.model.body(f"ur3e/link{i}").id][2] for i in (4, 6)}
        assert z[4] > z[6] + 0.05, (pos, z)

import mujoco
import numpy as np

from pipeline.sim import ur3e_constants as C
from pipeline.sim.arm import add_ur3e, flange_site_pose, forward_kinematics
from pipeline.sim.physics import apply_solver_options


def _model():
    spec = mujoco.MjSpec()
    apply_solver_options(spec, 1 / 480)
    add_ur3e(spec, (0.0, 0.0, 0.0))
    m = spec.compile()
    return m, mujoco.MjData(m)


def test_flange_matches_dh_forward_kinematics():
    m, d = _model()
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = rng.uniform(-C.JOINT_LIMIT, C.JOINT_LIMIT, 6)
        d.qpos[:6] = q
        mujoco.mj_kinematics(m, d)
        T, T_dh = flange_site_pose(m, d), forward_kinematics(q)
        assert np.linalg.norm(T[:3, 3] - T_dh[:3, 3]) < 1e-3
        cos = (np.trace(T[:3, :3].T @ T_dh[:3, :3]) - 1) / 2
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 0.1


def test_dh_reach_is_ur3e():
    # fully stretched: |a2| + |a3| + d6 ... the flange is ~0.5 m from the shoulder
    T = forward_kinematics([0, 0, 0, 0, 0, 0])
    assert np.isclose(T[0, 3], C.DH_A[1] + C.DH_A[2], atol=1e-9)
    assert np.isclose(T[2, 3], C.DH_D[0] - C.DH_D[4], atol=1e-9)


def test_joint_limits_and_servos_hold_pose_against_gravity():
    m, d = _model()
    for i, name in enumerate(C.JOINT_NAMES):
        j = m.joint(name)
        assert np.allclose(j.range, [-C.JOINT_LIMIT, C.JOINT_LIMIT])
        assert m.actuator(C.ACTUATOR_NAMES[i]).forcerange[1] == C.JOINT_TORQUE_LIMIT[i]
    q = np.array(C.HOME_Q) + np.array([0.3, 0.2, -0.3, 0.2, 0.1, 0.0])
    d.qpos[:6] = q
    d.ctrl[:6] = q
    for _ in range(480):
        mujoco.mj_step(m, d)
    assert np.max(np.abs(d.qpos[:6] - q)) < 2e-3  # gravity-compensated servos don't sag

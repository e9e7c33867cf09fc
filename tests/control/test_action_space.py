"""The arm's action spaces: pose differences invert, a session's commands encode into each space, the
space travels in the action names, and an ee_delta action moves the real arm where it says, through
the teleop IK, while a bad action holds the arm."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.config import SimConfig, replace
from pipeline.control.action_space import ARM_ACTION_NAMES, ArmActuation, SpaceArmPolicy, encode, space_of
from pipeline.control.trajectory import apply_delta, pose_delta
from pipeline.errors import ConfigError, UnknownNameError
from pipeline.sim.env import DexEnv, EnvOptions


def _pose(r: np.random.Generator) -> np.ndarray:
    q = r.normal(size=4)
    return np.concatenate([r.normal(size=3) * 0.2, q / np.linalg.norm(q)])


def test_pose_delta_and_apply_delta_invert():
    r = np.random.default_rng(0)
    for _ in range(50):
        a, b = _pose(r), _pose(r)
        back = apply_delta(a, pose_delta(a, b))
        np.testing.assert_allclose(back[:3], b[:3], atol=1e-12)
        assert abs(abs(float(back[3:] @ b[3:])) - 1) < 1e-12  # the same rotation (q and -q)
    np.testing.assert_allclose(pose_delta(a, a), 0, atol=1e-12)


def test_a_session_encodes_into_every_space():
    r = np.random.default_rng(1)
    cmd, q = r.normal(size=(4, 6)), r.normal(size=(4, 6))
    ee = np.stack([_pose(r) for _ in range(4)])
    target = [apply_delta(ee[0], [0.01, 0, 0, 0, 0, 0.1])]
    for _ in range(3):  # the operator's target moves 1 cm and 0.1 rad a tick
        target.append(apply_delta(target[-1], [0.01, 0, 0, 0, 0, 0.1]))
    target = np.stack(target)
    np.testing.assert_array_equal(encode("joint_abs", cmd, q, ee, target), cmd.astype(np.float32))
    np.testing.assert_allclose(encode("joint_delta", cmd, q, ee, target), cmd - q, atol=1e-6)
    ee_delta = encode("ee_delta", cmd, q, ee, target)
    assert ee_delta.shape == (4, 6) and ee_delta.dtype == np.float32
    np.testing.assert_allclose(ee_delta, np.tile([0.01, 0, 0, 0, 0, 0.1], (4, 1)), atol=1e-6)  # increments, whatever the measured poses do
    with pytest.raises(UnknownNameError, match="action space"):
        encode("cartesian", cmd, q, ee, target)


def test_the_space_travels_in_the_action_names():
    for space, names in ARM_ACTION_NAMES.items():
        assert space_of([f"arm.{n}" for n in names]) == space
    with pytest.raises(ConfigError, match="no action space"):
        space_of(["arm.a", "arm.b", "arm.c", "arm.d", "arm.e", "arm.f"])


class _Constant:
    name = "constant"

    def __init__(self, action):
        self.action = np.asarray(action, dtype=float)

    def reset(self, seed=None):
        pass

    def act(self, obs):
        return self.action


def test_an_ee_delta_action_moves_the_hand_where_it_says(catalog):
    sim = replace(SimConfig(), render=False, tactile=False)
    env = DexEnv(sim, catalog, EnvOptions(mode="arm", scene="pick_place"))
    try:
        obs, _ = env.reset(seed=2)
        start = obs["ee_pose"][:3].astype(float)
        step = np.array([0.004, 0.0, -0.002, 0.0, 0.0, 0.0])  # 4 mm +x and 2 mm down a tick: 0.13 m/s
        arm = SpaceArmPolicy(_Constant(step), ArmActuation("ee_delta", sim.hand, sim.control_hz))
        arm.reset(0)
        for _ in range(30):
            commands = arm.act(obs)
            assert commands.shape == (3, 6)  # three IK solves a tick, as the 90 Hz teleop loop
            obs, *_ = env.step({"arm": commands})
        np.testing.assert_allclose(arm.target[:3] - start, [0.12, 0.0, -0.06], atol=1e-6)  # the target is the actions added up
        np.testing.assert_allclose(obs["ee_command"][:3], arm.target[:3], atol=0.002)  # and the IK sent the arm there
        for _ in range(20):  # the arm catches up once the command stops
            obs, *_ = env.step({"arm": SpaceArmPolicy(_Constant(np.zeros(6)), arm.actuation).act(obs)})
        np.testing.assert_allclose(obs["ee_pose"][:3], obs["ee_command"][:3], atol=0.003)
        held = obs["arm_target"].copy()
        bad = SpaceArmPolicy(_Constant([np.nan, 0, 0, 0, 0, 0]), arm.actuation)
        np.testing.assert_array_equal(bad.act(obs)[0], held)  # NaN: the arm holds its target
        assert bad.rejected == 1
    finally:
        env.close()

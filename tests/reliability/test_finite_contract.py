"""Item 2 (and the guard on operators and policies): a NaN command is rejected, counted and the last
good target held; it never disables the arm."""

from __future__ import annotations

import numpy as np

from pipeline.config import SimConfig, TeleopConfig
from pipeline.control.ik import ArmIK
from pipeline.control.slots import HAND_POLICIES, make_hand_policy
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.teleop.arm_slot import OperatorArm
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, OperatorView, VRSample


def test_one_nan_arm_command_does_not_disable_the_arm(catalog):
    env = DexEnv(SimConfig(), catalog, EnvOptions(mode="arm", scene="single"))
    try:
        obs, _ = env.reset(seed=2)
        goal = obs["arm_target"] + np.array([0.3, -0.2, 0.2, 0.0, 0.1, 0.0])
        bad = goal.copy()
        bad[2] = np.nan  # one NaN in one joint of one command
        obs, *_, info = env.step({"arm": bad, "hand": obs["hand_target"]})
        assert info["rejected_commands"] == {"arm": 1} and np.isfinite(obs["arm_target"]).all()
        for _ in range(60):
            obs, *_, info = env.step({"arm": goal})
        assert np.abs(obs["arm_qpos"] - goal).max() < 0.02  # the 60 valid commands that follow drive the arm
        obs, *_, info = env.step({"hand": np.full(12, np.inf)})
        assert info["rejected_commands"] == {"arm": 1, "hand": 1} and np.isfinite(obs["hand_target"]).all()
    finally:
        env.close()


def test_a_nan_base_pose_holds_the_handheld_hand(catalog):
    env = DexEnv(SimConfig(), catalog, EnvOptions(mode="handheld", scene="single"))
    try:
        obs, _ = env.reset(seed=2)
        pose = obs["ee_pose"].astype(float)
        obs, *_, info = env.step({"base": np.full(7, np.nan)})
        assert info["rejected_commands"] == {"base": 1}
        assert np.abs(obs["ee_pose"][:3] - pose[:3]).max() < 0.002 and np.isfinite(obs["ee_pose"]).all()
    finally:
        env.close()


class _Broken:
    """A hand policy that emits NaN on every other call."""

    name = "broken"

    def __init__(self) -> None:
        self.k = 0

    def reset(self, seed=None) -> None: ...

    def act(self, obs):
        self.k += 1
        return np.full(12, np.nan if self.k % 2 == 0 else 0.3)


def test_registry_policies_are_guarded(monkeypatch, catalog):
    import pipeline.control.force_adaptive as fa

    monkeypatch.setitem(HAND_POLICIES, "broken", "pipeline.control.force_adaptive:make_broken")
    monkeypatch.setattr(fa, "make_broken", lambda **kw: _Broken(), raising=False)
    policy = make_hand_policy("broken", hand=hand_spec("xhand"), dt=1 / 30)
    obs = {"hand_target": np.zeros(12)}
    out = [policy.act(obs) for _ in range(4)]
    assert all(np.isfinite(a).all() for a in out) and np.allclose(out[1], 0.3)  # the last good action, held
    assert policy.rejected == 2


class _NaNOperator:
    rate_hz = VR_RATE_HZ

    def __init__(self) -> None:
        self.k = 0

    def read(self, view):
        self.k += 1
        pose = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
        if self.k == 5:
            pose[0] = np.nan
        return VRSample(t=self.k / 90, seq=self.k, pose=pose, buttons=Buttons(engage=True))


def test_a_nan_operator_sample_is_dropped_like_a_stale_one(sim):
    arm = OperatorArm(_NaNOperator(), ArmIK(sim.hand, 1 / VR_RATE_HZ), MappingLimits.from_config(TeleopConfig()), np.zeros(6), sim.control_hz)
    view = OperatorView(0.0, np.array([0.05, 0.0, 0.22, 0.5, -0.5, 0.5, -0.5]), np.zeros(7), None, False, True)
    ticks = [arm.tick({}, view) for _ in range(3)]
    assert arm.rejected == 1 and sum(t.stale for t in ticks) == 1
    assert all(np.isfinite(t.commands).all() for t in ticks)

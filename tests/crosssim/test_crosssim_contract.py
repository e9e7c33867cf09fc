"""Parity (b): BulletDexEnv keeps DexEnv's contract: observation keys, shapes, dtypes, info, errors."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.config import SimConfig, replace
from pipeline.crosssim.env import BulletDexEnv
from pipeline.sim.env import DexEnv, EnvOptions


def _first_step(cls: type, sim: SimConfig, catalog, options: EnvOptions) -> tuple[dict, dict, dict]:
    env = cls(sim, catalog, options)
    try:
        obs0, _ = env.reset(seed=3)
        act = {"hand": env.hand.open_targets()}
        if options.mode == "arm":
            act["arm"] = obs0["arm_target"]
        else:
            act["base"] = obs0["ee_pose"]
        obs, _, _, _, info = env.step(act)
        assert env.observation_space.contains(obs), sorted(k for k in obs if not env.observation_space[k].contains(obs[k]))
        return obs0, obs, info
    finally:
        env.close()


@pytest.mark.parametrize("mode, hand, render", [("handheld", "xhand", True), ("handheld", "coupled6", False), ("arm", "xhand", False)])
def test_same_observation_contract(catalog, mode: str, hand: str, render: bool) -> None:
    sim = replace(SimConfig(), hand=hand, render=render, image_height=24, image_width=32)
    options = EnvOptions(mode=mode)
    _, mj, mj_info = _first_step(DexEnv, sim, catalog, options)
    b0, bt, bt_info = _first_step(BulletDexEnv, sim, catalog, options)
    assert sorted(bt) == sorted(mj)
    for key in mj:
        assert bt[key].shape == mj[key].shape and bt[key].dtype == mj[key].dtype, key
    assert bt["tactile_raw"].shape == (5, 10, 12, 3)
    assert sorted(bt_info) == sorted(mj_info)
    assert sorted(bt_info["success"]) == sorted(mj_info["success"]) and sorted(bt_info["physics"]) == sorted(mj_info["physics"])
    assert bt_info["objects"] == mj_info["objects"]  # the same seeded object draw
    # the same frames and units: the object rests where MuJoCo's does, the hand is where it was put
    np.testing.assert_allclose(bt["object_pose"][:2], mj["object_pose"][:2], atol=0.005)
    np.testing.assert_allclose(bt["ee_pose"][:3], mj["ee_pose"][:3], atol=0.005)
    if mode == "handheld":  # the same quaternion, sign included (MuJoCo's starts at the pose it was given)
        np.testing.assert_allclose(bt["ee_pose"][3:], mj["ee_pose"][3:], atol=0.005)
    else:
        assert abs(float(np.dot(bt["ee_pose"][3:], mj["ee_pose"][3:]))) > 1 - 1e-4
    np.testing.assert_allclose(bt["hand_qpos"], mj["hand_qpos"], atol=0.02)
    if render:
        assert bt["image_scene_left"].std() > 1.0  # a picture, not a blank


def test_bad_commands_are_held_and_counted(catalog) -> None:
    env = BulletDexEnv(SimConfig(), catalog)
    try:
        with pytest.raises(RuntimeError, match="reset"):
            env.step({})
        obs, _ = env.reset(seed=0)
        nan = np.full(env.hand.n_actuators, np.nan)
        obs, *_, info = env.step({"hand": nan})
        assert info["rejected_commands"] == {"hand": 1}
        np.testing.assert_array_equal(obs["hand_target"], env.hand.open_targets().astype(np.float32))
        with pytest.raises(KeyError, match="arm mode"):
            env.step({"arm": np.zeros(6)})
    finally:
        env.close()

"""Parity (c) on a few objects: the grasp check's scripted grasp, unchanged, holds the same objects
in PyBullet as in MuJoCo; the held object's weight is carried by the hand's contact forces; the
coupled hand's linkages hold. The whole catalog is benchmarks/crosssim_parity.py."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.config import GraspCheckConfig, SimConfig, replace
from pipeline.control.grasp_planner import closing_synergy
from pipeline.crosssim.env import BulletDexEnv
from pipeline.crosssim.tactile import force_on_robot
from pipeline.rollout.grasp_check import scripted_grasp
from pipeline.sim.env import DexEnv, EnvOptions

CFG = GraspCheckConfig(hold_s=1.0)
FAMILIES = ("cylinder", "box", "sphere")


def _first_of(catalog, family: str) -> str:
    df = catalog.df
    return str(df[(df["family"] == family) & (df["split"] == "hand_train")]["name"].iloc[0])


@pytest.mark.parametrize("family", FAMILIES)
def test_scripted_grasp_holds_in_both_simulators(catalog, family: str) -> None:
    name = _first_of(catalog, family)
    verdicts = {}
    for cls in (DexEnv, BulletDexEnv):
        env = cls(SimConfig(), catalog, EnvOptions(max_time_s=60.0))
        try:
            r = scripted_grasp(env, name, CFG, seed=0)
        finally:
            env.close()
        verdicts[cls.__name__] = r
        assert not r.unstable, (cls.__name__, r)
    mj, bt = verdicts["DexEnv"], verdicts["BulletDexEnv"]
    assert mj.held and bt.held, (mj, bt)
    assert bt.lift_m == pytest.approx(mj.lift_m, abs=0.02)


def test_a_can_stays_in_the_grip_through_the_lift(catalog) -> None:
    """The purple soda can slid 3 cm out of Bullet's grip during the lift (lift 6.6 cm against
    MuJoCo's 9.5) while the operator's weld jumped to each 30 Hz target (docs/crosssim.md, the
    weld's tracking); it is lifted as far as in MuJoCo now."""
    lifts = {}
    for cls in (DexEnv, BulletDexEnv):
        env = cls(SimConfig(), catalog, EnvOptions(max_time_s=60.0))
        try:
            r = scripted_grasp(env, "purple soda can", CFG, seed=0)
        finally:
            env.close()
        assert r.held, (cls.__name__, r)
        lifts[cls.__name__] = r.lift_m
    assert lifts["BulletDexEnv"] == pytest.approx(lifts["DexEnv"], abs=0.01), lifts


@pytest.mark.parametrize("family", ["sphere", "box"])
def test_held_weight_is_carried_by_hand_contacts(catalog, family: str) -> None:
    """The held object is at rest, so the hand's contact forces on it (normal and friction) balance its
    weight: this checks the contact-force convention the tactile pads are read with (force_on_robot),
    and that a grasp is friction, not interpenetration. With the friction forces' sign the wrong way
    round the sum is ~18x the weight."""
    name = _first_of(catalog, family)
    env = BulletDexEnv(SimConfig(), catalog, EnvOptions(max_time_s=60.0))
    try:
        r = scripted_grasp(env, name, CFG, seed=0)
        assert r.held
        w = env.world
        assert not w.client.getContactPoints(bodyA=w.objects[0], bodyB=0)  # off the table (body 0): the hand alone holds it
        total = -sum(force_on_robot(p) for p in w.client.getContactPoints(bodyA=w.robot, bodyB=w.objects[0]))  # on the object
        weight = w.object_mass[0] * 9.81
        assert total[2] == pytest.approx(weight, rel=0.1)
        assert np.hypot(*total[:2]) < 0.1 * weight
        obs = env._observe()
        assert obs["tactile_raw"][..., 0].sum() > 1.0  # the fingertips feel the grasp
    finally:
        env.close()


def test_coupled_hand_follows_its_linkages(catalog) -> None:
    env = BulletDexEnv(replace(SimConfig(), hand="coupled6", tactile=False), catalog)
    try:
        obs, _ = env.reset(seed=0, options={"hand_pose": (0.05, 0.0, 0.4, 0.5, -0.5, 0.5, -0.5)})  # in the air
        for _ in range(20):
            obs, *_ = env.step({"hand": closing_synergy(env.hand, 0.6)})
        c, w = env.world.client, env.world
        for cp in env.hand.couplings:
            follower = c.getJointState(w.robot, w.joints["hand/" + cp.follower])[0]
            leader = c.getJointState(w.robot, w.joints["hand/" + cp.leader])[0]
            assert leader > 0.2 and follower == pytest.approx(cp.ratio * leader, abs=0.01), cp
    finally:
        env.close()

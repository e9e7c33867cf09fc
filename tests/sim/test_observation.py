"""Deferred taxels (DexEnv.defer_tactile): the same values as an eager read, read only when asked for, never stale."""

import numpy as np
import pytest

from pipeline.config import HandDemosConfig, SimConfig
from pipeline.control.slots import make_hand_policy
from pipeline.data.schema import Source
from pipeline.rollout.hand_demo import Recording, plan_hand_demos, run_handheld_grasp
from pipeline.sim.env import TACTILE_KEYS, DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.sim.observation import Observation, StaleObservationError


class Replanning:
    """A stand-in for a chunked policy (a VLA): reads the observation every `every` ticks, holds its action between."""

    name = "replanning"

    def __init__(self, inner, every: int) -> None:
        self.inner, self.every, self.tick, self.action, self.reads = inner, every, 0, None, 0

    def reset(self, seed=None) -> None:
        self.inner.reset(seed)
        self.tick = 0

    def reads_observation(self) -> bool:
        return self.tick % self.every == 0

    def act(self, obs):
        if self.reads_observation():
            self.action = self.inner.act(obs)
            self.reads += 1
        self.tick += 1
        return self.action


def test_deferred_taxels_equal_an_eager_read_and_go_stale_after_a_step(catalog, sim):
    envs = []
    for defer in (False, True):
        env = DexEnv(sim, catalog, EnvOptions(mode="handheld", scene="clutter", n_objects=3))
        env.defer_tactile = defer
        envs.append(env)
    (eager, _), (lazy, _) = (env.reset(seed=5) for env in envs)
    assert isinstance(lazy, Observation) and not isinstance(eager, Observation)
    assert list(lazy) == list(eager) and all(k in lazy for k in TACTILE_KEYS)  # same keys, same order, nothing read yet
    assert lazy.deferred() == TACTILE_KEYS
    previous, read = lazy, False
    for k in range(40):  # close the hand over the scene: contacts, so the taxels are not all zero
        action = {"hand": eager["hand_target"] + 0.05 * k, "base": eager["ee_pose"] - np.array([0, 0, 0.002 * k, 0, 0, 0, 0])}
        (eager, *_), (lazy, *_) = (env.step(action) for env in envs)
        if not read:  # the last tick's observation, never read: its taxels are gone with the step
            with pytest.raises(StaleObservationError, match="tactile_raw"):
                previous["tactile_raw"]
        read = k % 3 == 0  # read on some ticks only, as a replanning policy does
        if read:
            for key in eager:
                np.testing.assert_array_equal(lazy[key], eager[key], err_msg=f"tick {k}: {key}")
        previous = lazy
    (eager, *_), (lazy, *_) = (env.step({}) for env in envs)
    assert lazy.deferred() == TACTILE_KEYS
    lazy["tactile_force"]  # one read gives every deferred part, readable after the next step
    envs[1].step({})
    np.testing.assert_array_equal(lazy["tactile_raw"], eager["tactile_raw"])
    assert eager["tactile_raw"].sum() > 0
    for env in envs:
        env.close()


def test_a_grasp_without_frames_has_the_same_outcome(catalog):
    """Recording(frames=False) (an evaluation's) defers the taxels; a replanning policy's grasp ends the same."""
    spec = plan_hand_demos(HandDemosConfig(n_controller=1, n_teleop=0), catalog, 0)[0]
    runs, reads = [], []
    for recording in (Recording(), Recording(frames=False)):
        inner = make_hand_policy("force_adaptive", hand=hand_spec("xhand"), dt=1 / 30, seed=spec.seed, params=spec.controller)
        policy = Replanning(inner, every=4)
        runs.append(run_handheld_grasp(SimConfig(), catalog, (spec.object,), spec.seed, spec.operator, policy, Source.POLICY, recording))
        reads.append(policy.reads)
    with_frames, without = runs
    assert with_frames.frames and not without.frames
    assert reads[0] == reads[1] > 5
    assert (without.held, without.lift_m, without.hold_force_n, without.hold_slip_mm, without.health) == (
        with_frames.held, with_frames.lift_m, with_frames.hold_force_n, with_frames.hold_slip_mm, with_frames.health)  # fmt: skip
    assert with_frames.hold_force_n > 0


def test_a_recording_without_frames_takes_no_approach_or_cameras():
    with pytest.raises(ValueError, match="records nothing"):
        Recording(frames=False, approach=True)
    with pytest.raises(ValueError, match="records nothing"):
        Recording(frames=False, cameras=("wrist",))

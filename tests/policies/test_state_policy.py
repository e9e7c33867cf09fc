"""The privileged-state policy: its inputs are relative and current (moving the whole scene changes
nothing), chunked targets stay inside their episode, behaviour cloning learns a function of its
inputs, the kept weights are the best on held-out episodes, and the loaded policy plans every
n_action_steps from env observations without reading a camera."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.policies.state_policy import FEATURES, StatePolicy, StatePolicyConfig, chunk_targets, privileged_features, train_state_policy
from pipeline.sim.physics import quat_from_axis_angle, quat_mul

PALM_DOWN = np.array([0.5, -0.5, 0.5, -0.5])
NAMES = [f"arm.ee_{a}" for a in ("dx", "dy", "dz", "rx", "ry", "rz")] + [f"hand.j{i}" for i in range(12)]


def _frame(shift=(0.0, 0.0), yaw: float = 0.0, n: int = 1) -> dict[str, np.ndarray]:
    """A hand over an object beside a target region, the whole scene shifted by `shift` and turned by `yaw`."""
    turn = np.array(quat_from_axis_angle((0, 0, 1), yaw))
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    at = lambda xy: R @ np.asarray(xy) + np.asarray(shift)  # noqa: E731
    ee = np.array([*at((0.05, 0.02)), 0.2, *quat_mul(turn, PALM_DOWN)])
    obj = np.array([*at((0.08, 0.1)), 0.04, *quat_mul(turn, quat_from_axis_angle((0, 0, 1), 0.3))])
    region = np.array([*at((0.06, -0.12)), 0.06])
    rep = lambda a: np.repeat(np.asarray(a, dtype=np.float64)[None], n, axis=0)  # noqa: E731
    return {"ee": rep(ee), "obj": rep(obj), "region": rep(region), "q": rep(np.linspace(0, 1, 12)), "tau": rep(np.zeros(12)),
            "size": rep((0.06, 0.06, 0.1)), "offset": rep((0.01, 0.0, 0.0, 0.0, 0.0, 0.0))}  # fmt: skip


def _features(f: dict[str, np.ndarray]) -> np.ndarray:
    return privileged_features(f["ee"], f["obj"], f["region"], f["q"], f["tau"], f["size"], f["offset"])


def test_the_inputs_are_relative_and_current():
    base = _features(_frame())
    assert base.shape == (1, FEATURES + 24)
    shifted = _features(_frame(shift=(0.2, -0.3)))
    np.testing.assert_allclose(shifted, base, atol=1e-6)  # the same scene elsewhere on the table: the same inputs
    turned = _features(_frame(yaw=0.5))
    in_hand = slice(3, 12)  # the object from the hand, in the hand's frame, and its orientation there: unchanged by a turn
    np.testing.assert_allclose(turned[:, in_hand], base[:, in_hand], atol=1e-6)
    moved = _frame()
    moved["obj"][:, 0] += 0.03  # the object itself moved: the inputs follow it
    assert abs(_features(moved)[0, 0] - base[0, 0] - 0.03) < 1e-6


def test_chunks_repeat_the_last_action_of_their_episode():
    actions = np.arange(5, dtype=np.float32)[:, None]
    chunks = chunk_targets(actions, np.array([0, 0, 0, 1, 1]), 3)
    assert chunks[..., 0].tolist() == [[0, 1, 2], [1, 2, 2], [2, 2, 2], [3, 4, 4], [4, 4, 4]]


def _episodes(n_episodes: int, length: int, seed: int = 0):
    """Actions a fixed linear function of the features: learnable exactly."""
    r = np.random.default_rng(seed)
    x = r.normal(size=(n_episodes * length, FEATURES + 24)).astype(np.float32)
    w = r.normal(size=(FEATURES + 24, 18)).astype(np.float32) / 5
    return x, (x @ w).astype(np.float32), np.repeat(np.arange(n_episodes), length)


def test_behaviour_cloning_learns_and_keeps_the_best_checkpoint(tmp_path):
    x, actions, episodes = _episodes(n_episodes=80, length=8)
    cfg = StatePolicyConfig(hidden=64, layers=2, chunk=1, n_action_steps=1, steps=600, batch_size=64, eval_every=100)
    result = train_state_policy(x, actions, episodes, [78, 79], "ee_delta", NAMES, cfg, seed=0, out_dir=tmp_path, progress=False)
    losses = [row["val_loss"] for row in result.curve]
    assert result.val_loss == min(losses) and result.val_loss < 0.1 * losses[0]  # normalised: predicting the mean is ~1
    meta = json.loads((tmp_path / "config.json").read_text())
    assert meta["in_dim"] == FEATURES + 24 and meta["action_dim"] == 18 and meta["action_space"] == "ee_delta" and meta["action_names"] == NAMES


def _obs(f: dict[str, np.ndarray], t: int = 0) -> dict[str, np.ndarray]:
    from pipeline.control.trajectory import apply_delta

    ee = f["ee"][t]
    return {"ee_pose": ee.astype(np.float32), "object_pose": f["obj"][t].astype(np.float32), "hand_qpos": f["q"][t].astype(np.float32),
            "hand_effort": f["tau"][t].astype(np.float32), "ee_command": apply_delta(ee, f["offset"][t]).astype(np.float32)}  # fmt: skip


def test_the_policy_reads_env_observations_and_plans_every_n_action_steps(tmp_path):
    f = _frame(n=7)
    x = _features(f)
    actions = np.random.default_rng(1).normal(size=(7, 18)).astype(np.float32)
    cfg = StatePolicyConfig(hidden=16, layers=1, chunk=4, n_action_steps=3, steps=5, batch_size=4, eval_every=5)
    train_state_policy(x, actions, np.zeros(7, int), [], "ee_delta", NAMES, cfg, seed=0, out_dir=tmp_path, progress=False)
    policy = StatePolicy(tmp_path, f["region"][0], f["size"][0])
    assert policy.action_space == "ee_delta" and not policy.reads_observation()
    np.testing.assert_allclose(policy.features(_obs(f)), x[:1], atol=1e-5)  # the same inputs from an observation as from a dataset
    plans = []
    original = policy.net.forward
    policy.net.forward = lambda v: plans.append(1) or original(v)
    observations = [_obs(f, t) for t in range(7)]
    for obs in observations:
        assert policy.act(obs).shape == (18,) and policy.act(obs) is policy.act(obs)  # once per observation
    assert len(plans) == 3  # ticks 0, 3, 6
    with pytest.raises(ConfigError, match="not a privileged-state policy"):
        StatePolicy(tmp_path / "nothing", f["region"][0], f["size"][0])

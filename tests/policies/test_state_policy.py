"""The privileged-state policy: chunked targets stay inside their episode, behaviour cloning learns a
function of [state | privileged], the kept checkpoint is the best on held-out episodes, and the loaded
policy plans every n_action_steps without reading a camera."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.policies.state_policy import PRIVILEGED_DIM, StatePolicy, StatePolicyConfig, chunk_targets, privileged_inputs, train_state_policy


def test_chunks_repeat_the_last_action_of_their_episode():
    actions = np.arange(5, dtype=np.float32)[:, None]
    chunks = chunk_targets(actions, np.array([0, 0, 0, 1, 1]), 3)
    assert chunks[..., 0].tolist() == [[0, 1, 2], [1, 2, 2], [2, 2, 2], [3, 4, 4], [4, 4, 4]]


def test_privileged_inputs():
    x = privileged_inputs(np.arange(7), (0.4, -0.1, 0.05))
    assert x.shape == (PRIVILEGED_DIM,) and x[-3:].tolist() == pytest.approx([0.4, -0.1, 0.05])
    assert privileged_inputs(np.arange(7), None)[-3:].tolist() == [0, 0, 0]


def _episodes(n_episodes: int, length: int, seed: int = 0):
    """Actions a fixed linear function of [state | privileged]: learnable exactly."""
    r = np.random.default_rng(seed)
    state = r.normal(size=(n_episodes * length, 18)).astype(np.float32)
    privileged = np.repeat(r.normal(size=(n_episodes, PRIVILEGED_DIM)), length, axis=0).astype(np.float32)
    w = r.normal(size=(18 + PRIVILEGED_DIM, 18)).astype(np.float32) / 5
    actions = np.concatenate([state, privileged], 1) @ w
    return state, privileged, actions.astype(np.float32), np.repeat(np.arange(n_episodes), length)


def test_behaviour_cloning_learns_and_keeps_the_best_checkpoint(tmp_path):
    state, privileged, actions, episodes = _episodes(n_episodes=80, length=8)
    cfg = StatePolicyConfig(hidden=64, layers=2, chunk=1, n_action_steps=1, steps=600, batch_size=64, eval_every=100)
    result = train_state_policy(state, privileged, actions, episodes, [78, 79], cfg, seed=0, out_dir=tmp_path, progress=False)
    losses = [row["val_loss"] for row in result.curve]
    assert result.val_loss == min(losses) and result.val_loss < 0.1 * losses[0]  # normalised: predicting the mean is ~1
    meta = json.loads((tmp_path / "config.json").read_text())
    assert meta["in_dim"] == 18 + PRIVILEGED_DIM and meta["action_dim"] == 18

    held_out = np.flatnonzero(episodes == 78)[5]
    policy = StatePolicy(tmp_path, privileged[held_out])
    obs = {"arm_qpos": state[held_out, :6], "hand_qpos": state[held_out, 6:]}
    action = policy.act(obs)
    assert action.shape == (18,) and policy.act(obs) is action  # once per observation object
    assert np.abs(action - actions[held_out]).mean() < 0.5 * np.abs(actions[held_out] - actions.mean(0)).mean()
    assert not policy.reads_observation()


def test_the_policy_plans_every_n_action_steps(tmp_path):
    state, privileged, actions, episodes = _episodes(n_episodes=3, length=20)
    cfg = StatePolicyConfig(hidden=16, layers=1, chunk=4, n_action_steps=3, steps=5, batch_size=8, eval_every=5)
    train_state_policy(state, privileged, actions, episodes, [2], cfg, seed=0, out_dir=tmp_path, progress=False)
    policy = StatePolicy(tmp_path, privileged[0])
    plans = []
    original = policy.net.forward
    policy.net.forward = lambda x: plans.append(1) or original(x)
    observations = [{"arm_qpos": state[t, :6], "hand_qpos": state[t, 6:]} for t in range(7)]  # alive: distinct ids
    for obs in observations:
        policy.act(obs)
    assert len(plans) == 3  # ticks 0, 3, 6
    with pytest.raises(ConfigError, match="not a privileged-state policy"):
        StatePolicy(tmp_path / "nothing", privileged[0])

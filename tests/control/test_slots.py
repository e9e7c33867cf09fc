"""The policy slots: every registered hand and arm policy builds by name and acts on a real env
observation; an unknown name lists the known ones; a LeRobot checkpoint drives either slot."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.config import LSTMHandConfig, SimConfig, TactileAEConfig, replace
from pipeline.control.slots import ARM_POLICIES, HAND_POLICIES, make_arm_policy, make_hand_policy
from pipeline.errors import UnknownNameError
from pipeline.policies.hand_data import HandDims
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec

HAND = hand_spec("xhand")
SIM = replace(SimConfig(), image_height=24, image_width=32, cameras=("wrist",), render=True)
TASK = "grasp the red mug"


def _obs(catalog, mode: str) -> dict:
    env = DexEnv(SIM, catalog, EnvOptions(mode=mode, scene="single", split="hand_train"))
    try:
        obs, _ = env.reset(seed=1)
        return obs
    finally:
        env.close()


def _lstm(tmp_path) -> str:
    from pipeline.policies.lstm_hand import LSTMHandPolicy, Normalization, input_dim

    dims = HandDims.of(HAND)
    norm = Normalization(np.zeros(input_dim(dims), np.float32), np.ones(input_dim(dims), np.float32))
    act = Normalization(np.zeros(dims.n_joints, np.float32), np.ones(dims.n_joints, np.float32))
    return str(LSTMHandPolicy.create(LSTMHandConfig(window=4, hidden_size=8), dims, norm, act, seed=0).save(tmp_path / "lstm.pt"))


def _encoder(tmp_path) -> str:
    from pipeline.policies.tactile_ae import TactileEncoder

    return str(TactileEncoder.create(TactileAEConfig(), HandDims.of(HAND).map_shape, np.ones(3, np.float32), seed=0).save(tmp_path / "ae.pt"))


def _dexvla(tmp_path, arm: bool, action_stats: bool = False) -> str:
    """A tiny DexVLA checkpoint reading what the env gives: wrist camera, state, force and latent tactile.
    action_stats: actions unnormalised with a mean and std other than 0 and 1."""
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.policies.factory import make_pre_post_processors

    from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy
    from pipeline.sim.ur3e_constants import JOINTS

    names = [f"arm.{j}" for j in JOINTS] * arm + [f"hand.{a.joint}" for a in HAND.actuators]
    state = PolicyFeature(FeatureType.STATE, (len(names),))
    inputs = {
        "observation.images.wrist": PolicyFeature(FeatureType.VISUAL, (3, SIM.image_height, SIM.image_width)),
        "observation.state": state,
        "observation.tactile.force": PolicyFeature(FeatureType.STATE, (5, 3)),
        "observation.tactile.latent": PolicyFeature(FeatureType.STATE, (5, 128)),
    }
    config = DexVLAConfig(
        device="cpu", input_features=inputs, output_features={"action": PolicyFeature(FeatureType.ACTION, (len(names),))},
        action_feature_names=names, cameras=["wrist"], tactile="force_spatial", feature_enhancement=arm,
        dim_model=32, n_heads=2, n_trunk_layers=1, dim_feedforward=64, dim_expert=32, n_expert_layers=1,
        expert_dim_feedforward=64, enhancement_hidden_dim=32, tactile_gate_hidden_dim=16, vision_channels=[8, 16],
        vision_token_grid=[1, 2], chunk_size=6, n_action_steps=3, num_inference_steps=4, tokenizer_max_length=12,
    )  # fmt: skip
    torch.manual_seed(0)
    policy = DexVLAPolicy(config)
    stats = {k: {"mean": torch.zeros(ft.shape[-1]), "std": torch.ones(ft.shape[-1])} for k, ft in
             {**config.input_features, **config.output_features}.items() if ft.type is not FeatureType.VISUAL}  # fmt: skip
    if action_stats:
        n = len(names)
        stats["action"] = {"mean": torch.linspace(-0.3, 0.7, n), "std": torch.linspace(0.2, 1.3, n)}
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    out = tmp_path / ("armhand" if arm else "hand") / ("scaled" if action_stats else "unit")
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return str(out)


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(UnknownNameError, match="unknown hand policy 'lsmt'; known hand policies: force_adaptive, hand_teleop, lerobot, lstm"):
        make_hand_policy("lsmt", hand=HAND, dt=1 / 30)
    with pytest.raises(UnknownNameError, match="known arm policies: lerobot, replay"):
        make_arm_policy("scripted", hand=HAND, dt=1 / 30)


def test_every_hand_policy_acts_on_a_handheld_observation(catalog, tmp_path):
    obs = _obs(catalog, "handheld")
    options = {
        "force_adaptive": {}, "hand_teleop": {}, "lstm": {"checkpoint": _lstm(tmp_path)},
        "lerobot": {"path": _dexvla(tmp_path, arm=False), "task": TASK, "tactile_encoder": _encoder(tmp_path)},
    }  # fmt: skip
    assert set(options) == set(HAND_POLICIES)  # a new registry entry needs a line here
    for name, opts in options.items():
        policy = make_hand_policy(name, hand=HAND, dt=1 / 30, seed=3, **opts)
        policy.reset()
        a = policy.act(obs)
        assert a.shape == (HAND.n_actuators,) and np.isfinite(a).all(), name
        again = make_hand_policy(name, hand=HAND, dt=1 / 30, seed=3, **opts)
        again.reset()
        np.testing.assert_array_equal(again.act(obs), a, err_msg=f"{name}: the same seed gives the same first action")


def test_every_arm_policy_acts_on_an_arm_observation(catalog, tmp_path):
    obs = _obs(catalog, "arm")
    targets = np.tile(obs["arm_target"], (5, 1)) + np.linspace(0, 0.1, 5)[:, None]
    options = {"replay": {"targets": targets},
               "lerobot": {"path": _dexvla(tmp_path, arm=True), "task": TASK, "tactile_encoder": _encoder(tmp_path)}}  # fmt: skip
    assert set(options) == set(ARM_POLICIES)
    for name, opts in options.items():
        policy = make_arm_policy(name, hand=HAND, dt=1 / 30, seed=0, **opts)
        policy.reset()
        q = policy.act(obs)
        assert q.shape == (6,) and np.isfinite(q).all(), name
    hand = make_hand_policy("lerobot", hand=HAND, dt=1 / 30, **options["lerobot"])
    assert hand.act(obs).shape == (HAND.n_actuators,)  # the same arm-hand checkpoint drives the hand slot


def test_a_policy_that_needs_latents_says_which_file_is_missing(catalog, tmp_path):
    with pytest.raises(Exception, match="tactile_encoder"):
        make_hand_policy("lerobot", hand=HAND, dt=1 / 30, path=_dexvla(tmp_path, arm=False), task=TASK)
    with pytest.raises(Exception, match="run the lstm_hand stage"):
        make_hand_policy("lstm", hand=HAND, dt=1 / 30, checkpoint=tmp_path / "none.pt")
    with pytest.raises(Exception, match="trained for a hand of"):
        make_hand_policy("lstm", hand=hand_spec("coupled6"), dt=1 / 30, checkpoint=_lstm(tmp_path))


def test_a_cpu_policys_noise_is_seeded_as_torch_manual_seed_seeds_it():
    """The LeRobot slot seeds only the default generator for a CPU policy: the same noise as torch.manual_seed."""
    from pipeline.policies.lerobot_slot import _seed_noise

    module = torch.nn.Linear(2, 2)
    for seed in (0, 7, 2**31 - 2):
        _seed_noise(module, seed)
        ours = torch.randn(3, 16, 12)
        torch.manual_seed(seed)
        assert torch.equal(ours, torch.randn(3, 16, 12))


def test_the_dexvla_slot_acts_as_lerobots_select_action(catalog, tmp_path):
    """The slot post-processes each DexVLA chunk once, when planned; every action equals LeRobot's own path,
    post(select_action(pre(frame))) each tick, bit for bit (same noise seeds, unnormalised with real stats)."""
    from pipeline.policies.lerobot_slot import _seed_noise, load_policy

    path = _dexvla(tmp_path, arm=False, action_stats=True)
    slot = load_policy(path, TASK, tactile_encoder=_encoder(tmp_path), seed=3)
    policy, pre, post = slot.policy, slot.pre, slot.post
    env = DexEnv(SIM, catalog, EnvOptions(mode="handheld", scene="single", split="hand_train"))
    obs, _ = env.reset(seed=2)
    generator = torch.Generator().manual_seed(3)
    policy.reset()
    reads = 0
    for tick in range(8):
        reads += slot.reads_observation()
        assert slot.reads_observation() == (tick % policy.config.n_action_steps == 0), tick
        ours = slot.act(obs)
        if not policy._action_queue:
            with torch.random.fork_rng(devices=[]):
                _seed_noise(policy, int(torch.randint(0, 2**31 - 1, (1,), generator=generator)))
                theirs = post(policy.select_action(pre(slot._frame(obs))))
        else:
            theirs = post(policy.select_action({}))
        np.testing.assert_array_equal(ours, theirs.reshape(-1).numpy().astype(np.float64), err_msg=f"tick {tick}")
        obs, *_ = env.step({"hand": ours})
    env.close()
    assert reads == 3

"""DexVLA inside LeRobot: its factory builds and trains it, and a saved checkpoint alone restores it exactly."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import (
    get_policy_class,
    make_policy,
    make_policy_config,
    make_pre_post_processors,
)
from lerobot.utils.collate import lerobot_collate_fn

from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy

REPO = Path(__file__).resolve().parents[2]


def _loader(ds: LeRobotDataset, config: DexVLAConfig, batch_size: int) -> torch.utils.data.DataLoader:
    chunked = LeRobotDataset(
        ds.repo_id,
        root=ds.root,
        delta_timestamps=resolve_delta_timestamps(config, ds.meta),
        video_backend="pyav",
    )
    return torch.utils.data.DataLoader(
        chunked,
        batch_size=batch_size,
        shuffle=True,
        collate_fn=lerobot_collate_fn,
        generator=torch.Generator().manual_seed(0),
    )


def test_dexvla_is_registered_with_lerobot() -> None:
    assert PreTrainedConfig.get_choice_class("dexvla") is DexVLAConfig
    assert get_policy_class("dexvla") is DexVLAPolicy
    assert isinstance(make_policy_config("dexvla", device="cpu"), DexVLAConfig)


def test_lerobot_factory_builds_and_trains_it_on_a_lerobot_dataset(tiny, armhand_dataset) -> None:
    config = tiny(tactile="force_spatial", feature_enhancement=True)
    policy = make_policy(config, ds_meta=armhand_dataset.meta)
    assert isinstance(policy, DexVLAPolicy)
    assert policy.config.action_feature_names[:1] == ["arm.shoulder_pan"]  # filled by make_policy
    assert (
        "observation.tactile.raw" not in policy.config.input_features
    )  # the policy reads latents, not taxels
    pre, post = make_pre_post_processors(policy.config, dataset_stats=armhand_dataset.meta.stats)
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    before = {k: v.clone() for k, v in policy.state_dict().items()}
    policy.train()
    for batch in list(_loader(armhand_dataset, policy.config, 8))[:3]:
        loss, info = policy.forward(pre(batch))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        assert torch.isfinite(loss) and info["loss_arm"] > 0 and info["loss_hand"] > 0
    changed = [k for k, v in policy.state_dict().items() if not torch.equal(v, before[k])]
    assert any(k.startswith("model.trunk.") for k in changed) and any(
        k.startswith("model.camera_encoders.wrist") for k in changed
    )

    # A rollout step: raw observation in, unnormalised action out, in the dataset's units.
    frame = armhand_dataset[0]
    obs = {k: v for k, v in frame.items() if k.startswith("observation.")} | {"task": frame["task"]}
    action = post(policy.select_action(pre(obs)))
    assert action.shape == (1, 18)


def test_save_then_load_gives_identical_actions_for_the_same_noise(tiny, hand_dataset, tmp_path) -> None:
    config = tiny(tactile="force_spatial", cameras=["wrist"])
    policy = make_policy(config, ds_meta=hand_dataset.meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=hand_dataset.meta.stats)
    with torch.no_grad():  # move off the initialisation so a silent fallback to fresh weights would show
        for p in policy.parameters():
            p.add_(0.01 * torch.randn_like(p))
    policy.save_pretrained(tmp_path)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)

    loaded = DexVLAPolicy.from_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path))
    frame = next(iter(_loader(hand_dataset, policy.config, 4)))
    obs = {k: v for k, v in frame.items() if k.startswith("observation.")} | {"task": frame["task"]}
    noise = torch.randn(4, config.chunk_size, 12, generator=torch.Generator().manual_seed(3))
    a = post(policy.predict_action_chunk(pre(obs), noise=noise))
    b = post2(loaded.predict_action_chunk(pre2(obs), noise=noise))
    assert torch.equal(a, b)
    assert (
        loaded.config.tactile == "force_spatial"
        and loaded.config.input_features == policy.config.input_features
    )
    stats = hand_dataset.meta.stats["action"]
    assert not torch.allclose(
        a, torch.as_tensor(stats["mean"]).float().expand_as(a)
    )  # unnormalised, not zeros


def test_enhancement_on_and_off_expose_the_same_interface(tiny, armhand_dataset) -> None:
    results = {}
    for enhance in (False, True):
        policy = make_policy(tiny(feature_enhancement=enhance), ds_meta=armhand_dataset.meta)
        pre, _ = make_pre_post_processors(policy.config, dataset_stats=armhand_dataset.meta.stats)
        batch = pre(next(iter(_loader(armhand_dataset, policy.config, 4))))
        loss, info = policy.forward(batch)
        per_sample, _ = policy.forward(batch, reduction="none")
        results[enhance] = (
            loss.shape,
            per_sample.shape,
            policy.predict_action_chunk(batch).shape,
            policy.select_action(batch).shape,
            info,
        )
    off, on = results[False], results[True]
    assert off[:4] == on[:4]
    assert set(on[4]) - set(off[4]) == {"loss_arm", "loss_hand"}
    assert on[4]["loss"] == pytest.approx(
        on[4]["loss_main"] + 0.2 * (on[4]["loss_arm"] + on[4]["loss_hand"]), rel=1e-5
    )


@pytest.mark.skipif(
    importlib.util.find_spec("accelerate") is None,
    reason="lerobot-train needs lerobot[training] (accelerate)",
)
def test_lerobot_train_discovers_and_trains_the_plugin(armhand_dataset, tmp_path) -> None:
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "lerobot.scripts.lerobot_train",
        "--policy.type=dexvla",
        "--policy.discover_packages_path=pipeline.policies.dexvla",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.dim_model=32",
        "--policy.n_heads=2",
        "--policy.n_trunk_layers=1",
        "--policy.dim_expert=32",
        "--policy.n_expert_layers=1",
        "--policy.vision_channels=[8,16]",
        "--policy.chunk_size=6",
        "--policy.n_action_steps=3",
        f"--dataset.repo_id={armhand_dataset.repo_id}",
        f"--dataset.root={armhand_dataset.root}",
        "--dataset.video_backend=pyav",
        f"--output_dir={out}",
        "--steps=2",
        "--batch_size=4",
        "--save_freq=2",
        "--log_freq=1",
        "--num_workers=0",
        "--wandb.enable=false",
        "--env_eval_freq=0",
    ]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
        "OMP_NUM_THREADS": "1",
    }
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    saved = out / "checkpoints" / "last" / "pretrained_model"
    policy = DexVLAPolicy.from_pretrained(saved)
    assert policy.config.dim_model == 32

"""Helpers for the DexVLA tests: feature dicts as make_policy builds them, and normalised random batches."""

from __future__ import annotations

from pathlib import Path

import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from pipeline.policies.dexvla import DexVLAConfig, synthetic


def policy_features(
    cameras: tuple[str, ...] = ("wrist",),
    action_dim: int = 18,
    tactile: bool = True,
    image_hw: tuple[int, int] = (24, 32),
) -> tuple[dict[str, PolicyFeature], dict[str, PolicyFeature], list[str]]:
    """Input features, output features and action names as make_policy would set them from a dataset."""
    inputs = {f"observation.images.{c}": PolicyFeature(FeatureType.VISUAL, (3, *image_hw)) for c in cameras}
    inputs["observation.state"] = PolicyFeature(FeatureType.STATE, (action_dim,))
    if tactile:
        inputs["observation.tactile.force"] = PolicyFeature(FeatureType.STATE, (5, 3))
        inputs["observation.tactile.latent"] = PolicyFeature(FeatureType.STATE, (5, 128))
    names = list(synthetic.ARM_NAMES + synthetic.HAND_NAMES)[-action_dim:]
    return inputs, {"action": PolicyFeature(FeatureType.ACTION, (action_dim,))}, names


def random_batch(config: DexVLAConfig, batch_size: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A normalised batch (the preprocessor's output format) for every input the config reads."""
    g = torch.Generator().manual_seed(seed)
    batch: dict[str, torch.Tensor] = {}
    for key, ft in config.input_features.items():
        if ft.type is FeatureType.VISUAL:
            batch[key] = torch.rand(batch_size, *ft.shape, generator=g)
        else:
            batch[key] = torch.randn(batch_size, *ft.shape, generator=g)
    if config.use_language:
        length = config.tokenizer_max_length
        batch["observation.language.tokens"] = torch.randint(
            3, config.language_vocab_size, (batch_size, length), generator=g
        )
        mask = torch.ones(batch_size, length, dtype=torch.bool)
        mask[:, length // 2 :] = False
        batch["observation.language.attention_mask"] = mask
    batch["action"] = torch.randn(batch_size, config.chunk_size, config.action_dim, generator=g)
    batch["action_is_pad"] = torch.zeros(batch_size, config.chunk_size, dtype=torch.bool)
    batch["action_is_pad"][0, -2:] = True
    return batch


def dataset_root(ds: LeRobotDataset) -> Path:
    return Path(ds.root)


def tiny_checkpoint(
    out: Path, action_names: list[str], cameras: tuple[str, ...], image_hw: tuple[int, int], extra_state: dict[str, int] | None = None,
    state_dim: int | None = None, seed: int = 0,
) -> str:
    """A tiny random DexVLA saved as a LeRobot pretrained_model folder (no tactile input): cameras, language,
    `observation.state` (`state_dim`, default the action's width) and `extra_state` {key: dim}. Unit stats."""
    from lerobot.policies.factory import make_pre_post_processors

    from pipeline.policies.dexvla import DexVLAPolicy

    inputs = {f"observation.images.{c}": PolicyFeature(FeatureType.VISUAL, (3, *image_hw)) for c in cameras}
    inputs["observation.state"] = PolicyFeature(FeatureType.STATE, (state_dim or len(action_names),))
    inputs |= {k: PolicyFeature(FeatureType.STATE, (d,)) for k, d in (extra_state or {}).items()}
    config = DexVLAConfig(
        device="cpu", input_features=inputs, output_features={"action": PolicyFeature(FeatureType.ACTION, (len(action_names),))},
        action_feature_names=list(action_names), cameras=list(cameras), tactile="none", extra_state=list(extra_state or {}),
        dim_model=32, n_heads=2, n_trunk_layers=1, dim_feedforward=64, dim_expert=32, n_expert_layers=1, expert_dim_feedforward=64,
        vision_channels=[8, 16], vision_token_grid=[1, 2], chunk_size=6, n_action_steps=3, num_inference_steps=2, tokenizer_max_length=12,
    )  # fmt: skip
    torch.manual_seed(seed)
    policy = DexVLAPolicy(config)
    stats = {k: {"mean": torch.zeros(ft.shape[-1]), "std": torch.full((ft.shape[-1],), 0.01 if k == "action" else 1.0)}
             for k, ft in {**config.input_features, **config.output_features}.items() if ft.type is not FeatureType.VISUAL}  # fmt: skip
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    out.mkdir(parents=True, exist_ok=True)
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return str(out)

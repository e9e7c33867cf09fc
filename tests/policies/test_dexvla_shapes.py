"""Shapes and dtypes of DexVLA's outputs for every input combination, with enhancement and routing on and off."""

from __future__ import annotations

import pytest
import torch
from dexvla_helpers import policy_features, random_batch

from pipeline.policies.dexvla import DexVLAPolicy

COMBOS = [
    # cameras, language, state, tactile, routing, enhancement, action_dim
    ((), True, False, "none", "uniform", False, 12),
    (("wrist",), False, False, "none", "uniform", False, 12),
    (("wrist",), True, True, "force", "uniform", False, 12),
    (("wrist",), True, True, "force_spatial", "uniform", False, 12),  # DexGrasp-VLA, force + spatial
    ((), False, True, "force_spatial", "phase_gated", False, 12),
    (("wrist", "scene_left", "scene_right"), True, True, "none", "uniform", False, 18),  # pi_uni-origin
    (("wrist", "scene_left", "scene_right"), True, True, "none", "uniform", True, 18),  # pi_uni-enhance
    (("wrist", "scene_left"), True, True, "force_spatial", "uniform", True, 18),  # uniform tactile fusion
    (("wrist", "scene_left"), True, True, "force_spatial", "phase_gated", True, 18),  # phase-gated tactile
    (("wrist",), False, True, "force", "phase_gated", True, 18),
]


@pytest.mark.parametrize("cameras,language,state,tactile,routing,enhance,action_dim", COMBOS)
def test_outputs_have_documented_shapes_and_dtypes(
    tiny, cameras, language, state, tactile, routing, enhance, action_dim
) -> None:
    inputs, outputs, names = policy_features(
        cameras=("wrist", "scene_left", "scene_right"), action_dim=action_dim
    )
    config = tiny(
        input_features=inputs,
        output_features=outputs,
        action_feature_names=names,
        cameras=list(cameras),
        use_language=language,
        use_state=state,
        tactile=tactile,
        tactile_routing=routing,
        feature_enhancement=enhance,
    )
    policy = DexVLAPolicy(config)
    read = {f"observation.images.{c}" for c in cameras} | ({"observation.state"} if state else set())
    read |= {"observation.tactile.force"} if tactile != "none" else set()
    read |= {"observation.tactile.latent"} if tactile == "force_spatial" else set()
    assert set(policy.config.input_features) == read  # only what the config asks for is read and normalised

    batch = random_batch(policy.config, batch_size=3)
    policy.train()
    loss, info = policy.forward(batch)
    assert loss.shape == () and loss.dtype == torch.float32 and torch.isfinite(loss)
    assert set(info) >= {"loss", "loss_main"} and all(isinstance(v, float) for v in info.values())
    assert ("loss_arm" in info and "loss_hand" in info) == enhance
    per_sample, _ = policy.forward(batch, reduction="none")
    assert per_sample.shape == (3,)
    loss.backward()
    assert all(
        p.grad is not None for p in policy.parameters() if p.requires_grad
    ), "every parameter gets a gradient"

    chunk = policy.predict_action_chunk(batch)
    assert chunk.shape == (3, config.chunk_size, action_dim) and chunk.dtype == torch.float32
    assert torch.isfinite(chunk).all()
    policy.reset()
    action = policy.select_action(batch)
    assert action.shape == (3, action_dim) and action.dtype == torch.float32
    gate = policy.last_tactile_gate
    if tactile == "none":
        assert gate is None
    else:
        assert gate is not None and gate.shape == (3,) and ((gate > 0) & (gate <= 1)).all()
        assert bool((gate == 1).all()) == (routing == "uniform")

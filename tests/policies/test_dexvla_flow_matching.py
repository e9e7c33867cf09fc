"""The action expert's recipe: K Euler steps, execute n then replan, and flow matching keeps multimodal actions."""

from __future__ import annotations

import pytest
import torch
from dexvla_helpers import policy_features, random_batch
from lerobot.configs import FeatureType, PolicyFeature
from torch import nn

from pipeline.policies.dexvla import DexVLAPolicy, flow_matching

H, A = 4, 2


def _bimodal(n: int, g: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Same observation distribution, action chunk all +1 or all -1 with equal probability."""
    mode = torch.randint(0, 2, (n,), generator=g).float() * 2 - 1
    actions = mode[:, None, None] * torch.ones(n, H, A) + 0.05 * torch.randn(n, H, A, generator=g)
    return 0.1 * torch.randn(n, 3, generator=g), actions


def test_flow_matching_samples_both_modes_where_mse_collapses_to_the_mean(tiny) -> None:
    torch.manual_seed(0)
    config = tiny(
        chunk_size=H,
        n_action_steps=2,
        num_inference_steps=10,
        cameras=[],
        use_language=False,
        input_features={"observation.state": PolicyFeature(FeatureType.STATE, (3,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (A,))},
    )
    policy = DexVLAPolicy(config).train()
    regressor = nn.Sequential(nn.Linear(3, 64), nn.GELU(), nn.Linear(64, H * A))
    opt_flow = torch.optim.AdamW(policy.parameters(), lr=2e-3)
    opt_mse = torch.optim.AdamW(regressor.parameters(), lr=2e-3)
    g = torch.Generator().manual_seed(0)
    for _ in range(200):
        state, actions = _bimodal(64, g)
        loss, _ = policy.forward({"observation.state": state, "action": actions})
        opt_flow.zero_grad()
        loss.backward()
        opt_flow.step()
        mse = (regressor(state).view(-1, H, A) - actions).pow(2).mean()
        opt_mse.zero_grad()
        mse.backward()
        opt_mse.step()

    obs = {"observation.state": torch.zeros(256, 3)}
    noise = torch.randn(256, H, A, generator=torch.Generator().manual_seed(1))
    sampled = policy.predict_action_chunk(obs, noise=noise).mean(dim=(1, 2))
    assert (sampled > 0.5).float().mean() > 0.2, "flow matching must sample the +1 mode"
    assert (sampled < -0.5).float().mean() > 0.2, "flow matching must sample the -1 mode"
    assert (sampled.abs() < 0.5).float().mean() < 0.15, "few samples fall between the modes"
    with torch.no_grad():
        regressed = regressor(obs["observation.state"]).mean(dim=1)
    assert regressed.abs().max() < 0.3, "the MSE regressor predicts the mean of the two modes"


def test_inference_integrates_k_euler_steps_and_replans_every_n_actions(tiny) -> None:
    inputs, outputs, names = policy_features(tactile=False)
    policy = DexVLAPolicy(
        tiny(
            input_features=inputs,
            output_features=outputs,
            num_inference_steps=7,
            chunk_size=6,
            n_action_steps=4,
        )
    )
    expert_calls = []  # reference path: one velocity v_t per Euler step
    policy.model.action_expert.action_out_proj.register_forward_hook(lambda *_: expert_calls.append(1))
    batch = random_batch(policy.config, 1)
    policy.predict_action_chunk(batch, reference=True)
    assert len(expert_calls) == 7
    layer_steps = []  # optimised path: each expert layer once per Euler step
    original_step = flow_matching._LayerWeights.step
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(flow_matching._LayerWeights, "step", lambda self, *a: layer_steps.append(1) or original_step(self, *a))
        policy.predict_action_chunk(batch)
    assert len(layer_steps) == 7 * policy.config.n_expert_layers

    chunks = []
    original = policy.predict_action_chunk

    def counting(b: dict, **kw: object) -> torch.Tensor:
        chunk = original(b, **kw)
        chunks.append(chunk)
        return chunk

    policy.predict_action_chunk = counting  # type: ignore[method-assign]
    policy.reset()
    actions = [policy.select_action(batch) for _ in range(9)]
    assert len(chunks) == 3  # steps 0, 4, 8 replan
    assert torch.equal(actions[0], chunks[0][:, 0]) and torch.equal(actions[3], chunks[0][:, 3])
    assert torch.equal(actions[4], chunks[1][:, 0])
    policy.reset()
    policy.select_action(batch)
    assert len(chunks) == 4, "reset clears the queue, so the next action replans"


def test_same_noise_gives_the_same_chunk_and_new_noise_a_new_one(tiny) -> None:
    inputs, outputs, _ = policy_features()
    policy = DexVLAPolicy(tiny(input_features=inputs, output_features=outputs, tactile="force_spatial"))
    batch = random_batch(policy.config, 2)
    noise = torch.randn(2, policy.config.chunk_size, policy.config.action_dim)
    a = policy.predict_action_chunk(batch, noise=noise)
    assert torch.equal(a, policy.predict_action_chunk(batch, noise=noise))
    assert not torch.allclose(a, policy.predict_action_chunk(batch, noise=torch.randn_like(noise)))

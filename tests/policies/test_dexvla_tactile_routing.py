"""Tactile routing: uniform fusion always reads touch; the phase gate shuts it out or lets it in, and trains."""

from __future__ import annotations

import torch
from dexvla_helpers import policy_features, random_batch

from pipeline.policies.dexvla import DexVLAPolicy

TACTILE = ("observation.tactile.force", "observation.tactile.latent")


def _policy(tiny, routing: str, enhance: bool = True) -> DexVLAPolicy:
    inputs, outputs, names = policy_features(cameras=("wrist",))
    config = tiny(
        input_features=inputs,
        output_features=outputs,
        action_feature_names=names,
        tactile="force_spatial",
        tactile_routing=routing,
        feature_enhancement=enhance,
    )
    torch.manual_seed(0)
    return DexVLAPolicy(config).eval()


def _force_gate(policy: DexVLAPolicy, logit: float) -> None:
    last = policy.model.tactile_routing.gate.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(logit)


def _chunks_with_other_touch(policy: DexVLAPolicy) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    batch = random_batch(policy.config, 4, seed=1)
    other = dict(batch)
    for key in TACTILE:
        other[key] = torch.randn_like(batch[key]) * 3
    noise = torch.randn(
        4, policy.config.chunk_size, policy.config.action_dim, generator=torch.Generator().manual_seed(2)
    )
    with torch.no_grad():
        aux = (
            policy.model.encode(batch).enhanced.arm_actions - policy.model.encode(other).enhanced.arm_actions
        )
    return (
        policy.predict_action_chunk(batch, noise=noise),
        policy.predict_action_chunk(other, noise=noise),
        aux,
    )


def test_closed_gate_removes_tactile_information_and_uniform_does_not(tiny) -> None:
    uniform = _policy(tiny, "uniform")
    a, b, _ = _chunks_with_other_touch(uniform)
    assert not torch.allclose(a, b, atol=1e-4), "uniform fusion: other touch, other actions"

    gated = _policy(tiny, "phase_gated")
    _force_gate(gated, -40.0)
    a, b, aux = _chunks_with_other_touch(gated)
    assert gated.last_tactile_gate is not None and gated.last_tactile_gate.max() < 1e-12
    assert torch.allclose(a, b, atol=1e-5), "closed gate: actions do not depend on touch"
    assert aux.abs().max() < 1e-5, "closed gate: the auxiliary heads do not see touch either"


def test_open_gate_is_uniform_fusion(tiny) -> None:
    gated = _policy(tiny, "phase_gated")
    _force_gate(gated, 40.0)
    uniform = _policy(tiny, "uniform")
    missing, unexpected = uniform.load_state_dict(gated.state_dict(), strict=False)
    assert not missing and all(k.startswith("model.tactile_routing.gate.") for k in unexpected)
    batch = random_batch(gated.config, 3, seed=4)
    noise = torch.randn(3, gated.config.chunk_size, gated.config.action_dim)
    assert torch.allclose(
        gated.predict_action_chunk(batch, noise=noise),
        uniform.predict_action_chunk(batch, noise=noise),
        atol=1e-5,
    )


def test_gate_depends_on_contact_force_and_gets_gradients(tiny) -> None:
    policy = _policy(tiny, "phase_gated").train()
    batch = random_batch(policy.config, 4)
    loss, info = policy.forward(batch)
    loss.backward()
    gate_grads = [p.grad for p in policy.model.tactile_routing.gate.parameters()]
    assert all(g is not None and g.abs().sum() > 0 for g in gate_grads)
    assert 0.0 < info["tactile_gate"] < 1.0
    touched = dict(batch)
    touched["observation.tactile.force"] = batch["observation.tactile.force"] + 5.0
    g0, g1 = policy.model.tactile_gate(batch), policy.model.tactile_gate(touched)
    assert g0.shape == (4,) and not torch.allclose(g0, g1)

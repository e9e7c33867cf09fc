"""Arm-Hand Feature Enhancement: limb-specific features from z_share, auxiliary sub-action heads, z_fused."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from .features import ArmHandSplit


def _mlp(in_dim: int, hidden_dim: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden_dim), nn.GELU(), nn.Linear(hidden_dim, out_dim))


def weighted_mean(tokens: Tensor, key_bias: Tensor) -> Tensor:
    """Pool (B, N, D) tokens with weights exp(key_bias) (0 on padding, g on gated tactile) -> (B, D)."""
    weights = key_bias.exp()[..., None]
    return (tokens * weights).sum(dim=1) / weights.sum(dim=1).clamp_min(1e-6)


@dataclass
class EnhancedFeatures:
    """z_arm, z_hand: (B, N, D); z_fused: (B, N, 3D); arm/hand sub-action predictions: (B, H, n_arm/n_hand)."""

    z_arm: Tensor
    z_hand: Tensor
    z_fused: Tensor
    arm_actions: Tensor
    hand_actions: Tensor


class ArmHandFeatureEnhancement(nn.Module):
    """z_arm = E_arm(z_share), z_hand = E_hand(z_share); z_fused = [z_share, z_arm, z_hand].

    The auxiliary heads regress the normalised arm and hand sub-action chunks from the pooled
    limb features; their MSE losses are L_arm and L_hand in L_total = L_main + lambda (L_hand + L_arm).
    """

    def __init__(self, dim: int, hidden_dim: int, chunk_size: int, split: ArmHandSplit) -> None:
        super().__init__()
        self.chunk_size = chunk_size
        self.arm_encoder = _mlp(dim, hidden_dim, dim)  # E_arm
        self.hand_encoder = _mlp(dim, hidden_dim, dim)  # E_hand
        self.arm_head = _mlp(dim, hidden_dim, chunk_size * len(split.arm))
        self.hand_head = _mlp(dim, hidden_dim, chunk_size * len(split.hand))
        self.register_buffer("arm_index", torch.tensor(split.arm, dtype=torch.long), persistent=False)
        self.register_buffer("hand_index", torch.tensor(split.hand, dtype=torch.long), persistent=False)

    def forward(self, z_share: Tensor, key_bias: Tensor) -> EnhancedFeatures:
        """z_share: (B, N, D) trunk tokens; key_bias: (B, N) token biases."""
        z_arm = self.arm_encoder(z_share)
        z_hand = self.hand_encoder(z_share)
        b = z_share.shape[0]
        arm_actions = self.arm_head(weighted_mean(z_arm, key_bias)).view(b, self.chunk_size, -1)
        hand_actions = self.hand_head(weighted_mean(z_hand, key_bias)).view(b, self.chunk_size, -1)
        return EnhancedFeatures(
            z_arm, z_hand, torch.cat([z_share, z_arm, z_hand], dim=-1), arm_actions, hand_actions
        )

    def auxiliary_losses(
        self, features: EnhancedFeatures, actions: Tensor, valid: Tensor
    ) -> tuple[Tensor, Tensor]:
        """actions: (B, H, A) normalised targets; valid: (B, H) bool -> per-sample (L_arm, L_hand), each (B,)."""
        arm_err = (features.arm_actions - actions.index_select(-1, self.arm_index)).pow(2).mean(-1)
        hand_err = (features.hand_actions - actions.index_select(-1, self.hand_index)).pow(2).mean(-1)
        return masked_mean(arm_err, valid), masked_mean(hand_err, valid)


def masked_mean(values: Tensor, valid: Tensor) -> Tensor:
    """values: (B, H); valid: (B, H) bool -> (B,) mean over valid steps."""
    w = valid.to(values.dtype)
    return (values * w).sum(-1) / w.sum(-1).clamp_min(1.0)

"""The action expert: conditional flow matching over action chunks, pi0's recipe (openpi time convention)."""

from __future__ import annotations

import torch
from lerobot.policies.common.flow_matching import euler_integrate, sample_time_beta
from torch import Tensor, nn

from .transformer import Transformer


def sinusoidal_embedding(time: Tensor, dim: int, min_period: float, max_period: float) -> Tensor:
    """time: (B,) in [0, 1] -> (B, dim) sine-cosine embedding, as pi0 embeds the flow time."""
    fraction = torch.linspace(0.0, 1.0, dim // 2, device=time.device, dtype=torch.float64)
    period = min_period * (max_period / min_period) ** fraction
    angle = (2 * torch.pi / period)[None, :] * time[:, None].to(torch.float64)
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=1).to(torch.float32)


class ActionExpert(nn.Module):
    """Velocity field v(x_t, t | z): H action tokens attend to each other and cross-attend to the conditioning.

    Action tokens are pi0's: MLP([W a_t, sinusoid(t)]) + chunk position embedding.
    """

    def __init__(
        self,
        action_dim: int,
        chunk_size: int,
        dim: int,
        n_layers: int,
        n_heads: int,
        dim_feedforward: int,
        dropout: float,
        min_period: float,
        max_period: float,
    ) -> None:
        super().__init__()
        if dim % 2:
            raise ValueError(f"dim_expert={dim} must be even for the sinusoidal time embedding")
        self.dim, self.min_period, self.max_period = dim, min_period, max_period
        self.action_in_proj = nn.Linear(action_dim, dim)
        self.action_time_mlp_in = nn.Linear(2 * dim, dim)
        self.action_time_mlp_out = nn.Linear(dim, dim)
        self.position_embedding = nn.Parameter(torch.randn(1, chunk_size, dim) * 0.02)
        self.transformer = Transformer(n_layers, dim, n_heads, dim_feedforward, dropout, cross_attention=True)
        self.action_out_proj = nn.Linear(dim, action_dim)

    def forward(self, x_t: Tensor, time: Tensor, memory: Tensor, memory_bias: Tensor) -> Tensor:
        """x_t: (B, H, A) noisy actions; time: (B,); memory: (B, N, dim); memory_bias: (B, N) -> v_t (B, H, A)."""
        emb = self.action_in_proj(x_t)
        t_emb = sinusoidal_embedding(time, self.dim, self.min_period, self.max_period)[:, None].expand_as(emb)
        tokens = self.action_time_mlp_out(
            nn.functional.silu(self.action_time_mlp_in(torch.cat([emb, t_emb], dim=-1)))
        )
        tokens = tokens + self.position_embedding[:, : x_t.shape[1]]
        return self.action_out_proj(self.transformer(tokens, memory=memory, memory_bias=memory_bias))


class FlowMatching:
    """Training target and sampler for x_t = t * noise + (1 - t) * actions, t ~ Beta(alpha, beta) * scale + offset.

    The velocity target is u = noise - actions; sampling integrates K Euler steps from t = 1 (noise) to 0.
    """

    def __init__(self, beta_alpha: float, beta_beta: float, scale: float, offset: float) -> None:
        self.beta_alpha, self.beta_beta, self.scale, self.offset = beta_alpha, beta_beta, scale, offset

    def sample_time(self, batch_size: int, device: torch.device) -> Tensor:
        return sample_time_beta(
            batch_size, device, alpha=self.beta_alpha, beta=self.beta_beta, scale=self.scale, offset=self.offset
        )

    @staticmethod
    def loss(
        expert: ActionExpert, actions: Tensor, memory: Tensor, memory_bias: Tensor, noise: Tensor, time: Tensor
    ) -> Tensor:
        """Per-element squared error between predicted and target velocity: (B, H, A)."""
        t = time[:, None, None]
        x_t = t * noise + (1 - t) * actions
        v_t = expert(x_t, time, memory, memory_bias)
        return (v_t - (noise - actions)).pow(2)

    @staticmethod
    def sample(expert: ActionExpert, memory: Tensor, memory_bias: Tensor, noise: Tensor, num_steps: int) -> Tensor:
        """noise: (B, H, A) ~ N(0, I) -> actions (B, H, A) after `num_steps` Euler steps."""
        return euler_integrate(lambda x_t, t: expert(x_t, t, memory, memory_bias), noise, num_steps)

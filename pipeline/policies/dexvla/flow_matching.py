"""The action expert: conditional flow matching over action chunks, pi0's recipe (openpi time convention)."""

from __future__ import annotations

import torch
from lerobot.policies.common.flow_matching import euler_integrate, sample_time_beta
from torch import Tensor, nn

from .transformer import KeyValue, Transformer


def sinusoidal_frequencies(dim: int, min_period: float, max_period: float) -> Tensor:
    """(dim // 2,) angular frequencies 2 pi / period, periods log-spaced in [min_period, max_period] (pi0's)."""
    fraction = torch.linspace(0.0, 1.0, dim // 2, dtype=torch.float64)
    return (2 * torch.pi / (min_period * (max_period / min_period) ** fraction)).to(torch.float32)


def sinusoidal_embedding(time: Tensor, frequencies: Tensor) -> Tensor:
    """time: (B,) in [0, 1] -> (B, 2 * len(frequencies)) sine-cosine embedding of the flow time."""
    angle = frequencies[None, :] * time[:, None]
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=1)


class ActionExpert(nn.Module):
    """Velocity field v(x_t, t | z): H action tokens attend jointly to the conditioning tokens and to each other.

    Action tokens are pi0's: MLP([W a_t, sinusoid(t)]) + a position embedding over the chunk.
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
        self.register_buffer(
            "time_frequencies", sinusoidal_frequencies(dim, min_period, max_period), persistent=False
        )
        # pi0 embeds a token as MLP([W a_t, sinusoid(t)]). Its first layer acting on a concatenation is a sum
        # of two linear maps, and W folds into the action half, so the same function is computed here with
        # the time half run once per step instead of once per action token.
        self.action_in_proj = nn.Linear(action_dim, dim)
        self.time_mlp_in = nn.Linear(dim, dim, bias=False)
        self.action_time_mlp_out = nn.Linear(dim, dim)
        self.position_embedding = nn.Parameter(torch.randn(1, chunk_size, dim) * 0.02)
        self.transformer = Transformer(n_layers, dim, n_heads, dim_feedforward, dropout, memory_dim=dim)
        self.action_out_proj = nn.Linear(dim, action_dim)

    def memory_kv(self, memory: Tensor, memory_bias: Tensor) -> list[KeyValue]:
        """memory: (B, N, dim) conditioning tokens; memory_bias: (B, N) log-weights -> per-layer keys/values."""
        return self.transformer.memory_kv(memory, memory_bias)

    def forward(self, x_t: Tensor, time: Tensor, memory_kv: list[KeyValue], memory_bias: Tensor) -> Tensor:
        """x_t: (B, H, A) noisy actions; time: (B,); memory_kv from `memory_kv`; memory_bias: (B, N) -> v_t (B, H, A)."""
        t_emb = sinusoidal_embedding(time, self.time_frequencies)
        hidden = self.action_in_proj(x_t) + self.time_mlp_in(t_emb)[:, None]
        tokens = (
            self.action_time_mlp_out(nn.functional.silu(hidden)) + self.position_embedding[:, : x_t.shape[1]]
        )
        return self.action_out_proj(self.transformer(tokens, memory_kv=memory_kv, memory_bias=memory_bias))


class FlowMatching:
    """Training target and sampler for x_t = t * noise + (1 - t) * actions, t ~ Beta(alpha, beta) * scale + offset.

    The velocity target is u = noise - actions; sampling integrates K Euler steps from t = 1 (noise) to 0.
    """

    def __init__(self, beta_alpha: float, beta_beta: float, scale: float, offset: float) -> None:
        self.beta_alpha, self.beta_beta, self.scale, self.offset = beta_alpha, beta_beta, scale, offset

    def sample_time(self, batch_size: int, device: torch.device) -> Tensor:
        return sample_time_beta(
            batch_size,
            device,
            alpha=self.beta_alpha,
            beta=self.beta_beta,
            scale=self.scale,
            offset=self.offset,
        )

    @staticmethod
    def loss(
        expert: ActionExpert,
        actions: Tensor,
        memory: Tensor,
        memory_bias: Tensor,
        noise: Tensor,
        time: Tensor,
    ) -> Tensor:
        """Per-element squared error between predicted and target velocity: (B, H, A)."""
        t = time[:, None, None]
        x_t = t * noise + (1 - t) * actions
        v_t = expert(x_t, time, expert.memory_kv(memory, memory_bias), memory_bias)
        return (v_t - (noise - actions)).pow(2)

    @staticmethod
    def sample(
        expert: ActionExpert, memory: Tensor, memory_bias: Tensor, noise: Tensor, num_steps: int
    ) -> Tensor:
        """noise: (B, H, A) ~ N(0, I) -> actions (B, H, A) after `num_steps` Euler steps."""
        memory_kv = expert.memory_kv(memory, memory_bias)  # the observation is fixed over the K steps
        return euler_integrate(lambda x_t, t: expert(x_t, t, memory_kv, memory_bias), noise, num_steps)

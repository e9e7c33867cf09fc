"""Pre-norm transformer blocks with per-key additive biases (padding masks and the tactile gate share one path).

Blocks built with a `memory_dim` attend, in one attention, to a memory's keys/values and to their own
tokens: pi0's action expert, whose action tokens see the cached prefix and each other.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F  # noqa: N812

KeyValue = tuple[Tensor, Tensor]  # each (B, heads, S, head_dim)


class Attention(nn.Module):
    """Multi-head attention over [memory keys (optional); own keys], each key carrying a log-weight log w.

    A key of weight w gets log w added to its attention scores and its value scaled by w, so what a
    reader takes from it is scaled by at most w whatever the scores: w = 0 removes it (padding), w = 1
    leaves it alone, and the phase gate's w = g in (0, 1) lets tactile tokens in or keeps them out.
    """

    def __init__(self, dim: int, n_heads: int, dropout: float, memory_dim: int | None = None) -> None:
        super().__init__()
        if dim % n_heads != 0:
            raise ValueError(f"dim={dim} is not divisible by n_heads={n_heads}")
        self.n_heads, self.dropout = n_heads, dropout
        self.qkv_proj = nn.Linear(dim, 3 * dim)
        self.memory_kv_proj = nn.Linear(memory_dim, 2 * dim) if memory_dim else None
        self.out_proj = nn.Linear(dim, dim)

    def memory_kv(self, memory: Tensor, memory_bias: Tensor | None = None) -> KeyValue:
        """memory: (B, S, Dm); memory_bias: (B, S) log-weights -> keys and weighted values, each
        (B, heads, S, head_dim), reusable across calls."""
        if self.memory_kv_proj is None:
            raise ValueError("this attention was built without a memory")
        b, s, _ = memory.shape
        k, v = self.memory_kv_proj(memory).view(b, s, 2, self.n_heads, -1).permute(2, 0, 3, 1, 4)
        return k, v if memory_bias is None else v * memory_bias.exp()[:, None, :, None]

    def forward(
        self,
        x: Tensor,
        key_bias: Tensor | None = None,
        memory_kv: KeyValue | None = None,
        own_bias: Tensor | None = None,
    ) -> Tensor:
        """x: (B, L, D); own_bias: (B, L) log-weights of x's own keys; memory_kv from `memory_kv` (values already
        weighted); key_bias: (B, S + L) scores bias over [memory keys; own keys], or (B, L) without memory."""
        b, length, dim = x.shape
        q, k, v = (
            self.qkv_proj(x).view(b, length, 3, self.n_heads, dim // self.n_heads).permute(2, 0, 3, 1, 4)
        )
        if own_bias is not None:
            v = v * own_bias.exp()[:, None, :, None]
        if memory_kv is not None:
            k = torch.cat([memory_kv[0], k], dim=2)
            v = torch.cat([memory_kv[1], v], dim=2)
        mask = None if key_bias is None else key_bias[:, None, None, :].to(q.dtype)
        out = F.scaled_dot_product_attention(
            q, k, v, attn_mask=mask, dropout_p=self.dropout if self.training else 0.0
        )
        return self.out_proj(out.transpose(1, 2).reshape(b, length, dim))


class TransformerBlock(nn.Module):
    """x += Attn(LN x [, memory]); x += MLP(LN x)."""

    def __init__(
        self, dim: int, n_heads: int, dim_feedforward: int, dropout: float, memory_dim: int | None = None
    ) -> None:
        super().__init__()
        self.attn_norm = nn.LayerNorm(dim)
        self.attn = Attention(dim, n_heads, dropout, memory_dim)
        self.mlp_norm = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(
            nn.Linear(dim, dim_feedforward), nn.GELU(), nn.Dropout(dropout), nn.Linear(dim_feedforward, dim)
        )
        self.residual_dropout = nn.Dropout(dropout)

    def forward(
        self,
        x: Tensor,
        key_bias: Tensor | None = None,
        memory_kv: KeyValue | None = None,
        own_bias: Tensor | None = None,
    ) -> Tensor:
        """x: (B, L, D) -> (B, L, D); biases as in Attention.forward."""
        x = x + self.residual_dropout(self.attn(self.attn_norm(x), key_bias, memory_kv, own_bias))
        return x + self.residual_dropout(self.mlp(self.mlp_norm(x)))


class Transformer(nn.Module):
    """A stack of TransformerBlocks followed by a final LayerNorm."""

    def __init__(
        self,
        n_layers: int,
        dim: int,
        n_heads: int,
        dim_feedforward: int,
        dropout: float,
        memory_dim: int | None = None,
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList(
            TransformerBlock(dim, n_heads, dim_feedforward, dropout, memory_dim) for _ in range(n_layers)
        )
        self.final_norm = nn.LayerNorm(dim)

    def memory_kv(self, memory: Tensor, memory_bias: Tensor | None = None) -> list[KeyValue]:
        """Per-layer memory keys/values: computed once per observation, reused over the Euler steps."""
        return [layer.attn.memory_kv(memory, memory_bias) for layer in self.layers]

    def forward(
        self,
        x: Tensor,
        key_bias: Tensor | None = None,
        memory_kv: list[KeyValue] | None = None,
        memory_bias: Tensor | None = None,
    ) -> Tensor:
        """x: (B, L, D); key_bias: (B, L) log-weights of the tokens; memory_bias: (B, S) of the memory keys
        (memory_kv's values are already weighted by it) -> (B, L, D)."""
        own_bias, scores_bias = key_bias, key_bias
        if memory_kv is not None and (memory_bias is not None or key_bias is not None):
            b, length = x.shape[:2]
            own = key_bias if key_bias is not None else x.new_zeros(b, length)
            mem = memory_bias if memory_bias is not None else x.new_zeros(b, memory_kv[0][0].shape[2])
            scores_bias = torch.cat([mem, own], dim=1)
        for i, layer in enumerate(self.layers):
            x = layer(x, scores_bias, None if memory_kv is None else memory_kv[i], own_bias)
        return self.final_norm(x)


def padding_bias(mask: Tensor) -> Tensor:
    """(B, S) bool, True = real token -> (B, S) log-weights: 0 (weight 1) or -inf (weight 0)."""
    return torch.zeros(mask.shape, device=mask.device).masked_fill(~mask, float("-inf"))

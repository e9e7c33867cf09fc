"""Pre-norm transformer blocks with per-key additive biases (padding masks and the tactile gate share one path)."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F  # noqa: N812


class MultiHeadAttention(nn.Module):
    """Scaled dot-product attention; `key_bias` (B, S) is added to every query's score for key s.

    A bias of -inf removes a key (padding); log(w) scales a key's attention weight by w before
    renormalisation, which is how the phase gate lets tactile tokens in or keeps them out.
    """

    def __init__(self, dim: int, n_heads: int, dropout: float, context_dim: int | None = None) -> None:
        super().__init__()
        if dim % n_heads != 0:
            raise ValueError(f"dim={dim} is not divisible by n_heads={n_heads}")
        self.n_heads = n_heads
        self.dropout = dropout
        self.q_proj = nn.Linear(dim, dim)
        self.kv_proj = nn.Linear(context_dim or dim, 2 * dim)
        self.out_proj = nn.Linear(dim, dim)

    def forward(self, x: Tensor, context: Tensor | None = None, key_bias: Tensor | None = None) -> Tensor:
        """x: (B, L, D); context: (B, S, Dc) (defaults to x); key_bias: (B, S) float -> (B, L, D)."""
        context = x if context is None else context
        b, length, dim = x.shape
        hd = dim // self.n_heads
        q = self.q_proj(x).view(b, length, self.n_heads, hd).transpose(1, 2)
        k, v = self.kv_proj(context).view(b, context.shape[1], 2, self.n_heads, hd).permute(2, 0, 3, 1, 4)
        mask = None if key_bias is None else key_bias[:, None, None, :].to(q.dtype)
        out = F.scaled_dot_product_attention(
            q, k, v, attn_mask=mask, dropout_p=self.dropout if self.training else 0.0
        )
        return self.out_proj(out.transpose(1, 2).reshape(b, length, dim))


class TransformerBlock(nn.Module):
    """x += SelfAttn(LN x); optionally x += CrossAttn(LN x, memory); x += MLP(LN x)."""

    def __init__(
        self,
        dim: int,
        n_heads: int,
        dim_feedforward: int,
        dropout: float,
        cross_attention: bool = False,
        memory_dim: int | None = None,
    ) -> None:
        super().__init__()
        self.self_norm = nn.LayerNorm(dim)
        self.self_attn = MultiHeadAttention(dim, n_heads, dropout)
        self.cross_norm = nn.LayerNorm(dim) if cross_attention else None
        self.cross_attn = MultiHeadAttention(dim, n_heads, dropout, memory_dim) if cross_attention else None
        self.mlp_norm = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(
            nn.Linear(dim, dim_feedforward), nn.GELU(), nn.Dropout(dropout), nn.Linear(dim_feedforward, dim)
        )
        self.residual_dropout = nn.Dropout(dropout)

    def forward(
        self,
        x: Tensor,
        self_bias: Tensor | None = None,
        memory: Tensor | None = None,
        memory_bias: Tensor | None = None,
    ) -> Tensor:
        """x: (B, L, D); self_bias: (B, L); memory: (B, S, Dm); memory_bias: (B, S) -> (B, L, D)."""
        x = x + self.residual_dropout(self.self_attn(self.self_norm(x), key_bias=self_bias))
        if self.cross_attn is not None:
            if memory is None:
                raise ValueError("this block cross-attends and needs a memory")
            x = x + self.residual_dropout(self.cross_attn(self.cross_norm(x), memory, memory_bias))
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
        cross_attention: bool = False,
        memory_dim: int | None = None,
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList(
            TransformerBlock(dim, n_heads, dim_feedforward, dropout, cross_attention, memory_dim)
            for _ in range(n_layers)
        )
        self.final_norm = nn.LayerNorm(dim)

    def forward(
        self,
        x: Tensor,
        self_bias: Tensor | None = None,
        memory: Tensor | None = None,
        memory_bias: Tensor | None = None,
    ) -> Tensor:
        """x: (B, L, D) -> (B, L, D)."""
        for layer in self.layers:
            x = layer(x, self_bias, memory, memory_bias)
        return self.final_norm(x)


def padding_bias(mask: Tensor) -> Tensor:
    """(B, S) bool, True = real token -> (B, S) float additive bias: 0 or -inf."""
    return torch.zeros(mask.shape, device=mask.device).masked_fill(~mask, float("-inf"))

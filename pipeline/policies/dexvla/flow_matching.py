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
        self._weights_cache: tuple[tuple, tuple] | None = None  # `_inference_weights`: (parameter versions, weights)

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

    def integrate(self, noise: Tensor, memory_kv: list[KeyValue], memory_bias: Tensor, num_steps: int) -> Tensor:
        """`num_steps` Euler steps from noise (t = 1) to actions (t = 0): the same function as
        `euler_integrate(forward)`, with everything that does not depend on x_t computed once per chunk.

        The time term of every step (one matmul for all K), the biases that fold into it (action_in_proj,
        action_time_mlp_out + position embedding), the attention bias over [memory; own keys] (none when
        every key has weight 1) and the [memory; own] key and value buffers are made once per chunk, the
        transposed weights once per weights (`_inference_weights`); the K steps then run the expert's
        blocks as plain tensor ops (`_LayerWeights`, no dropout: inference only), writing their own keys
        and values into the buffers' tails. Equal to the reference within float rounding (summation
        order); tests/policies/test_frame_cache.py checks it.
        """
        b, h, _ = noise.shape
        dt = -1.0 / num_steps
        times = torch.tensor([1.0 + k * dt for k in range(num_steps)], dtype=torch.float32, device=noise.device)
        step_bias = self.time_mlp_in(sinusoidal_embedding(times, self.time_frequencies)) + self.action_in_proj.bias  # (K, D)
        token_bias = (self.position_embedding[0, :h] + self.action_time_mlp_out.bias).repeat(b, 1)  # (B * H, D)
        # Every key of weight 1 (no padding, uniform tactile: a rollout's usual case): no bias to add at all.
        scores_bias = None if not memory_bias.any() else torch.cat([memory_bias, memory_bias.new_zeros(b, h)], dim=1)
        mask = None if scores_bias is None else scores_bias[:, None, None, :]
        w_in, w_out, w_final_out, layers = self._inference_weights()
        final, out = self.transformer.final_norm, self.action_out_proj
        # [memory; own] keys and values of each layer, the memory part written once: a step fills the tail
        buffers = [tuple(torch.cat([m, m.new_empty(*m.shape[:2], h, m.shape[3])], dim=2) for m in kv) for kv in memory_kv]
        x_t = noise
        for k in range(num_steps):
            hidden = torch.matmul(x_t, w_in) + step_bias[k]
            x = torch.addmm(token_bias, nn.functional.silu(hidden).view(b * h, -1), w_out)  # (B * H, D)
            for weights, kv in zip(layers, buffers, strict=True):
                x = weights.step(x, b, h, kv, mask)
            x = nn.functional.layer_norm(x, final.normalized_shape, final.weight, final.bias, final.eps)
            x_t = x_t + dt * torch.addmm(out.bias, x, w_final_out).view(b, h, -1)
        return x_t

    def train(self, mode: bool = True) -> ActionExpert:
        self._weights_cache = None  # switching modes (a trainer's validation, `eval()` after a load) re-makes them
        return super().train(mode)

    def _inference_weights(self) -> tuple[Tensor, Tensor, Tensor, list[_LayerWeights]]:
        """`integrate`'s transposed weights, made again when a parameter changed (an optimiser step, a
        `load_state_dict` bump its version), moved, or the module switched train/eval mode. A write
        through `.data` bumps no version: call `train()`/`eval()` after one."""
        key = tuple((p.data_ptr(), p._version) for p in self.parameters())
        cached = self._weights_cache
        if cached is None or cached[0] != key:
            weights = (_t(self.action_in_proj.weight), _t(self.action_time_mlp_out.weight), _t(self.action_out_proj.weight),
                       [_LayerWeights(layer) for layer in self.transformer.layers])  # fmt: skip
            self._weights_cache = cached = (key, weights)
        return cached[1]


def _t(weight: Tensor) -> Tensor:
    """A Linear's weight (out, in) as a contiguous (in, out) matrix: addmm runs ~25 % faster on small inputs."""
    return weight.t().contiguous()


class _LayerWeights:
    """One TransformerBlock with memory, inference only, as plain tensor ops on (B * L, D) rows: the
    block's own forward (pre-norm attention over [memory; own keys], then the MLP) without module calls."""

    def __init__(self, layer: nn.Module) -> None:
        attn, mlp = layer.attn, layer.mlp
        self.norms = (layer.attn_norm, layer.mlp_norm)
        self.qkv = (attn.qkv_proj.bias, _t(attn.qkv_proj.weight))
        self.out = (attn.out_proj.bias, _t(attn.out_proj.weight))
        self.fc1 = (mlp[0].bias, _t(mlp[0].weight))
        self.fc2 = (mlp[3].bias, _t(mlp[3].weight))
        self.n_heads = attn.n_heads

    def step(self, x: Tensor, b: int, length: int, kv: KeyValue, mask: Tensor | None) -> Tensor:
        """x: (B * L, D) -> (B * L, D); kv: the layer's (B, heads, S + L, head_dim) key and value buffers,
        the memory's first, the last L rows this step's own (written here); mask: (B, 1, 1, S + L) or None."""
        d = x.shape[-1]
        n1, n2 = self.norms
        a = nn.functional.layer_norm(x, n1.normalized_shape, n1.weight, n1.bias, n1.eps)
        q, k, v = torch.addmm(self.qkv[0], a, self.qkv[1]).view(b, length, 3, self.n_heads, -1).permute(2, 0, 3, 1, 4)
        kv[0][:, :, -length:] = k
        kv[1][:, :, -length:] = v
        attended = nn.functional.scaled_dot_product_attention(q, kv[0], kv[1], attn_mask=mask)
        x = torch.addmm(x, attended.transpose(1, 2).reshape(b * length, d), self.out[1]) + self.out[0]
        a = nn.functional.layer_norm(x, n2.normalized_shape, n2.weight, n2.bias, n2.eps)
        return torch.addmm(x, nn.functional.gelu(torch.addmm(self.fc1[0], a, self.fc1[1])), self.fc2[1]) + self.fc2[0]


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
        expert: ActionExpert, memory: Tensor, memory_bias: Tensor, noise: Tensor, num_steps: int,
        reference: bool = False,
    ) -> Tensor:  # fmt: skip
        """noise: (B, H, A) ~ N(0, I) -> actions (B, H, A) after `num_steps` Euler steps.

        reference=True runs LeRobot's `euler_integrate` over the expert's forward (the training-time
        function), the definition `ActionExpert.integrate` is checked and benchmarked against.
        """
        memory_kv = expert.memory_kv(memory, memory_bias)  # the observation is fixed over the K steps
        if reference:
            return euler_integrate(lambda x_t, t: expert(x_t, t, memory_kv, memory_bias), noise, num_steps)
        return expert.integrate(noise, memory_kv, memory_bias, num_steps)

"""DexVLA as a LeRobot policy: observation tokens -> trunk (z_share) -> [enhancement] -> flow-matching action expert."""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_LANGUAGE_ATTENTION_MASK, OBS_LANGUAGE_TOKENS
from torch import Tensor, nn

from .configuration_dexvla import DexVLAConfig
from .enhancement import ArmHandFeatureEnhancement, EnhancedFeatures, masked_mean
from .features import camera_name, check_batch, image_tokens_key
from .flow_matching import ActionExpert, FlowMatching
from .language import InstructionEncoder
from .tactile_routing import TactileRouting, TactileTokenEncoder
from .token_cache import cached_tokens
from .transformer import Transformer, padding_bias
from .vision import CameraEncoder, ImageAugmentation


@dataclass
class Conditioning:
    """What the action expert attends to. memory: (B, N, dim_expert); memory_bias: (B, N);
    z_share: (B, N, dim_model); tactile_gate: (B,) or None; enhanced: limb features when enhancement is on."""

    memory: Tensor
    memory_bias: Tensor
    z_share: Tensor
    tactile_gate: Tensor | None
    enhanced: EnhancedFeatures | None


def trim_padding(tokens: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Drop trailing columns that are padding in every row: (B, L) -> (B, L') with L' the longest instruction.

    Padding keys carry weight 0 (log-weight -inf) in every attention and pooling, so no output changes;
    the trunk just stops computing tokens nobody reads (16 -> 5..12 language tokens for typical instructions).
    """
    if mask.all():
        return tokens, mask
    length = max(1, int(mask.any(0).nonzero().max()) + 1) if mask.any() else 1
    return tokens[:, :length], mask[:, :length]


class DexVLAModel(nn.Module):
    """The network. Takes a normalised batch (the preprocessor's output); knows nothing about LeRobot."""

    def __init__(self, config: DexVLAConfig) -> None:
        super().__init__()
        self.config = config
        inputs = config.inputs
        self.inputs = inputs
        d = config.dim_model
        self.augmentation = ImageAugmentation(config.image_shift_px, config.image_color_jitter)
        self.camera_encoders = nn.ModuleDict(
            {
                camera_name(k): CameraEncoder(config.vision_channels, config.vision_token_grid, d, config.vision_keypoints)
                for k in inputs.image_keys
            }
        )
        self.language_encoder = (
            InstructionEncoder(config.language_vocab_size, config.tokenizer_max_length, d)
            if inputs.use_language
            else None
        )
        state_dim = int(config.input_features[inputs.state_key].shape[0]) if inputs.state_key else 0
        self.state_proj = nn.Linear(config.padded_dim or state_dim, d) if inputs.state_key else None
        self.extra_state_proj = nn.ModuleDict(
            {k.replace(".", "_"): nn.Linear(int(config.input_features[k].shape[0]), d) for k in inputs.extra_state_keys}
        )
        self.tactile_encoder: TactileTokenEncoder | None = None
        self.tactile_routing: TactileRouting | None = None
        if inputs.tactile_force_key:
            n_tips = int(config.input_features[inputs.tactile_force_key].shape[0])
            latent_dim = (
                int(config.input_features[inputs.tactile_latent_key].shape[1])
                if inputs.tactile_latent_key
                else None
            )
            self.tactile_encoder = TactileTokenEncoder(n_tips, latent_dim, d)
            self.tactile_routing = TactileRouting(
                config.tactile_routing,
                state_dim,
                n_tips,
                config.tactile_gate_hidden_dim,
                config.tactile_gate_init_logit,
            )
        self.trunk = Transformer(
            config.n_trunk_layers, d, config.n_heads, config.dim_feedforward, config.dropout
        )
        self.feature_enhancement = (
            ArmHandFeatureEnhancement(
                d, config.enhancement_hidden_dim, config.chunk_size, config.arm_hand_split
            )
            if config.feature_enhancement
            else None
        )
        fused_dim = 3 * d if config.feature_enhancement else d
        self.condition_proj = nn.Linear(fused_dim, config.dim_expert)
        self.action_expert = ActionExpert(
            config.padded_dim or config.action_dim,
            config.chunk_size,
            config.dim_expert,
            config.n_expert_layers,
            config.n_heads,
            config.expert_dim_feedforward,
            config.dropout,
            config.min_period,
            config.max_period,
        )
        self.flow = FlowMatching(
            config.time_sampling_beta_alpha,
            config.time_sampling_beta_beta,
            config.time_sampling_scale,
            config.time_sampling_offset,
        )

    def pad(self, x: Tensor) -> Tensor:
        """(..., d) state or actions of this embodiment -> (..., padded_dim), zeros outside its slots (as is without padding)."""
        if not self.config.padded_dim:
            return x
        out = x.new_zeros(*x.shape[:-1], self.config.padded_dim)
        off = self.config.embodiment_offset
        out[..., off : off + x.shape[-1]] = x
        return out

    def unpad(self, x: Tensor) -> Tensor:
        """(..., padded_dim) -> this embodiment's (..., action_dim) slots."""
        if not self.config.padded_dim:
            return x
        off = self.config.embodiment_offset
        return x[..., off : off + self.config.action_dim]

    def _present(self, key: str, batch: Mapping[str, Tensor]) -> bool:
        """Whether camera `key` is in the batch (as images or cached tokens); always assumed without allow_missing_cameras."""
        return not self.config.allow_missing_cameras or key in batch or image_tokens_key(key) in batch

    @property
    def expected_keys(self) -> tuple[str, ...]:
        lang = (OBS_LANGUAGE_TOKENS, OBS_LANGUAGE_ATTENTION_MASK) if self.inputs.use_language else ()
        return self.inputs.keys + lang

    def _expected_in(self, batch: dict[str, Tensor]) -> tuple[str, ...]:
        """expected_keys, a camera's cached tokens standing in for its image where the batch has them."""
        return tuple(
            image_tokens_key(k) if k in self.inputs.image_keys and image_tokens_key(k) in batch else k
            for k in self.expected_keys
            if k not in self.inputs.image_keys or self._present(k, batch)
        )

    def image_tokens(self, key: str, batch: dict[str, Tensor]) -> Tensor:
        """(B, n_tokens, D) tokens of camera `key`: cached ones from the batch (frozen encoder), else encoded."""
        cached = batch.get(image_tokens_key(key))
        if cached is not None:
            return cached.to(torch.float32)
        return self.camera_encoders[camera_name(key)](self.augmentation(batch[key].to(torch.float32)))

    def tactile_gate(self, batch: dict[str, Tensor]) -> Tensor | None:
        """The routing gate g (B,) for a normalised batch: 1 under uniform routing, None without tactile."""
        if self.tactile_routing is None:
            return None
        state = batch[self.inputs.state_key] if self.inputs.state_key else None
        return self.tactile_routing(batch[self.inputs.tactile_force_key], state)[1]

    def embed_prefix(
        self, batch: dict[str, Tensor], trim_language: bool = True
    ) -> tuple[Tensor, Tensor, Tensor | None]:
        """Observation tokens in order images, language, state, extra state, tactile: (B, N, D), key bias (B, N), gate (B,).

        trim_language: drop language padding columns no row uses (see trim_padding; outputs unchanged)."""
        check_batch(batch, self._expected_in(batch))
        tokens: list[Tensor] = []
        biases: list[Tensor] = []

        def add(t: Tensor, bias: Tensor | None = None) -> None:
            tokens.append(t)
            biases.append(t.new_zeros(t.shape[:2]) if bias is None else bias)

        for key in self.inputs.image_keys:
            if self._present(key, batch):
                add(self.image_tokens(key, batch))
        if self.language_encoder is not None:
            lang, mask = batch[OBS_LANGUAGE_TOKENS], batch[OBS_LANGUAGE_ATTENTION_MASK].bool()
            if trim_language:
                lang, mask = trim_padding(lang, mask)
            add(self.language_encoder(lang), padding_bias(mask))
        state = batch[self.inputs.state_key] if self.inputs.state_key else None
        if self.state_proj is not None and state is not None:
            add(self.state_proj(self.pad(state))[:, None])
        for key in self.inputs.extra_state_keys:
            add(self.extra_state_proj[key.replace(".", "_")](batch[key])[:, None])
        gate = None
        if self.tactile_encoder is not None and self.tactile_routing is not None:
            force = batch[self.inputs.tactile_force_key]
            latent = batch[self.inputs.tactile_latent_key] if self.inputs.tactile_latent_key else None
            tactile_bias, gate = self.tactile_routing(force, state)
            add(self.tactile_encoder(force, latent), tactile_bias)
        return torch.cat(tokens, dim=1), torch.cat(biases, dim=1), gate

    def encode(self, batch: dict[str, Tensor], trim_language: bool = True) -> Conditioning:
        """Observation -> z_share (trunk) -> z_fused (enhancement, if on) -> expert memory."""
        prefix, key_bias, gate = self.embed_prefix(batch, trim_language)
        z_share = self.trunk(prefix, key_bias=key_bias)
        enhanced = (
            self.feature_enhancement(z_share, key_bias) if self.feature_enhancement is not None else None
        )
        z_fused = enhanced.z_fused if enhanced is not None else z_share
        return Conditioning(self.condition_proj(z_fused), key_bias, z_share, gate, enhanced)

    def compute_loss(
        self, batch: dict[str, Tensor], noise: Tensor | None = None, time: Tensor | None = None
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """Per-sample L_total (B,) and its parts (each (B,)) for a normalised batch with `action` (B, H, A)."""
        check_batch(batch, (ACTION,))
        actions = batch[ACTION]
        b, h, _ = actions.shape
        if h != self.config.chunk_size:
            raise ValueError(
                f"action chunk of {h} steps; this policy predicts chunk_size={self.config.chunk_size}"
            )
        valid = (
            ~batch["action_is_pad"].bool()
            if "action_is_pad" in batch
            else actions.new_ones(b, h, dtype=torch.bool)
        )
        cond = self.encode(batch)
        target = self.pad(actions)  # the loss below covers this embodiment's slots only
        noise = torch.randn_like(target) if noise is None else noise
        time = self.flow.sample_time(b, actions.device) if time is None else time
        velocity_error = self.unpad(FlowMatching.loss(self.action_expert, target, cond.memory, cond.memory_bias, noise, time))
        main = masked_mean(velocity_error.mean(-1), valid)  # mean over action dims, then valid steps
        parts = {"loss_main": main}
        total = main
        if self.feature_enhancement is not None and cond.enhanced is not None:
            l_arm, l_hand = self.feature_enhancement.auxiliary_losses(cond.enhanced, actions, valid)
            parts.update(loss_arm=l_arm, loss_hand=l_hand)
            total = main + self.config.enhancement_lambda * (l_hand + l_arm)
        if cond.tactile_gate is not None:
            parts["tactile_gate"] = cond.tactile_gate.detach()
        return total, parts

    @torch.inference_mode()
    def sample_actions(
        self, batch: dict[str, Tensor], noise: Tensor | None = None, reference: bool = False
    ) -> tuple[Tensor, Tensor | None]:
        """Normalised action chunk (B, H, A) integrated from `noise` (B, H, A; padded_dim wide with padding), and the tactile gate (B,).

        reference=True: the unoptimised path (language padding kept, LeRobot's Euler loop over the
        expert's forward), same outputs within float rounding; for tests and benchmarks."""
        cond = self.encode(batch, trim_language=not reference)
        b = cond.memory.shape[0]
        shape = (b, self.config.chunk_size, self.config.padded_dim or self.config.action_dim)
        if noise is None:
            noise = torch.randn(shape, device=cond.memory.device)
        elif tuple(noise.shape) != shape:
            raise ValueError(f"noise has shape {tuple(noise.shape)}; expected {shape}")
        actions = FlowMatching.sample(
            self.action_expert, cond.memory, cond.memory_bias, noise, self.config.num_inference_steps, reference
        )
        return self.unpad(actions), cond.tactile_gate


@functools.lru_cache(maxsize=1)
def cpu_has_bf16() -> bool:
    """Whether this CPU has bfloat16 arithmetic units (AVX512-BF16 or AMX-BF16), from /proc/cpuinfo."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "").split()
    except OSError:
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def uses_bf16(mode: str, device: str = "cpu") -> bool:
    """train_autocast resolved here: "bf16" -> True, "off" -> False, "auto" -> on a CPU with bf16 units only."""
    return mode == "bf16" or (mode == "auto" and device == "cpu" and cpu_has_bf16())


class DexVLAPolicy(PreTrainedPolicy):
    """The LeRobot policy: `forward` gives the loss, `predict_action_chunk` / `select_action` serve rollouts.

    Batches are normalised by the processor from `make_dexvla_pre_post_processors`; actions come out
    normalised and the postprocessor unnormalises them.
    """

    config_class = DexVLAConfig
    name = "dexvla"

    def __init__(self, config: DexVLAConfig, **kwargs: Any) -> None:
        # make_policy also passes dataset_stats / dataset_meta: normalisation lives in the processor.
        super().__init__(config)
        config.validate_features()
        self.config: DexVLAConfig = config
        self.model = DexVLAModel(config)
        if config.freeze_vision:
            self.model.camera_encoders.requires_grad_(False)
        self.last_tactile_gate: Tensor | None = None
        self.reset()

    def cache_image_tokens(
        self, frames: Mapping[str, Any], folder: str | Path, seed: int, progress: bool = True
    ) -> dict[str, Any]:
        """Under freeze_vision: camera key -> (total_frames, views, n_tokens, D) tokens of the frozen encoders
        for `frames` (camera key -> (total_frames, H, W, 3) uint8), cached in `folder/tokens`; {} otherwise."""
        if not self.config.freeze_vision:
            return {}
        encoders = {k: self.model.camera_encoders[camera_name(k)] for k in self.model.inputs.image_keys if k in frames}
        return cached_tokens(
            encoders, frames, folder, self.model.augmentation, self.config.vision_token_views, seed, progress
        )

    def get_optim_params(self) -> list[dict[str, Any]]:
        return [{"params": [p for p in self.parameters() if p.requires_grad]}]

    def reset(self) -> None:
        """Clear the queue of planned actions; call when the environment resets."""
        self._action_queue: deque[Tensor] = deque(maxlen=self.config.n_action_steps)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """(B, H, A) normalised actions; pass `noise=` (B, H, A) for a reproducible sample
        (`reference=True` for the unoptimised path, see DexVLAModel.sample_actions)."""
        if self.training or self.model.training:  # eval() walks every module: 0.5 ms a call
            self.eval()
        actions, gate = self.model.sample_actions(batch, kwargs.get("noise"), kwargs.get("reference", False))
        # Cloned outside inference mode, so callers may modify them in place.
        self.last_tactile_gate = None if gate is None else gate.clone()
        return actions.clone()

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """(B, A): the next action; replans every n_action_steps from the first n of a fresh chunk."""
        if self.training or self.model.training:  # eval() walks every module: 0.5 ms a call
            self.eval()
        if not self._action_queue:
            chunk = self.predict_action_chunk(batch, **kwargs)[:, : self.config.n_action_steps]
            self._action_queue.extend(chunk.transpose(0, 1))
        return self._action_queue.popleft()

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict[str, Any]]:
        """Training loss L_total (scalar, or (B,) with reduction='none') and logging-friendly parts."""
        device = self.model.condition_proj.weight.device.type
        autocast = self.training and uses_bf16(self.config.train_autocast, device)
        with torch.autocast(device, dtype=torch.bfloat16, enabled=autocast):
            per_sample, parts = self.model.compute_loss(batch)
        per_sample = per_sample.float()
        info: dict[str, Any] = {k: float(v.detach().mean()) for k, v in parts.items()}
        info["loss"] = float(per_sample.detach().mean())
        if reduction == "none":
            return per_sample, info
        return per_sample.mean(), info

"""The hand copilot's model and training configs (tactile autoencoder, LSTM hand policy).

Plain frozen dataclasses without torch, so pipeline/config.py can validate the `tactile_ae` and
`lstm_hand` sections of params.yaml without importing the models.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pipeline.errors import ConfigError

# A field with this metadata key is not read from params.yaml (pipeline/config.py rejects it there).
DERIVED = "derived"

TAXEL_ROWS = 10  # proximal -> distal
TAXEL_COLS = 12  # across the pad


@dataclass(frozen=True)
class TactileAEConfig:
    """Size of the tactile autoencoder.

    latent_dim: size of the spatial tactile latent per fingertip (the paper's 128).
    channels: conv widths (c_full, c_half): c_full at the taxel resolution 10 x 12, c_half at 5 x 6
        after one stride-2 conv. The encoder is conv3x3(3->c_full), conv3x3/2(c_full->c_half),
        conv3x3(c_half->c_half), linear(c_half*5*6 -> latent_dim); the decoder mirrors it with a
        4x4 stride-2 transposed conv back to 10 x 12. GELU between layers, none on the latent.
    """

    latent_dim: int = 128
    channels: tuple[int, int] = (16, 32)

    def __post_init__(self) -> None:
        if self.latent_dim < 1:
            raise ConfigError(f"tactile_ae.latent_dim must be >= 1, got {self.latent_dim}")
        if len(self.channels) != 2 or min(self.channels) < 1:
            raise ConfigError(f"tactile_ae.channels must be two widths >= 1, got {self.channels}")
        if TAXEL_ROWS % 2 or TAXEL_COLS % 2:  # the stride-2 bottleneck halves the grid exactly
            raise ConfigError(f"taxel grid {TAXEL_ROWS}x{TAXEL_COLS} must have even sides")


@dataclass(frozen=True)
class TactileAETrainConfig:
    """How the tactile autoencoder is trained. One sample is one fingertip's taxel map.

    steps: optimiser steps. batch_size: maps per step.
    lr: AdamW peak learning rate, reached after warmup_steps of linear warmup, then a cosine decay to
        lr * final_lr_fraction. weight_decay: AdamW weight decay.
    empty_fraction: share of each batch drawn from no-contact maps; the rest are contact maps, drawn in
        shuffled passes. No-contact maps are most frames: sampled as they occur they would dominate the
        loss, left out the latent of "no contact" would drift.
    contact_threshold_n: a map is a contact map when any taxel component exceeds this magnitude (N).
    val_fraction: share of episodes held out, as whole episodes.
    eval_every: steps between training-curve points.
    max_eval_maps: held-out contact maps scored at each curve point (a fixed sample); final metrics use all.
    torch_threads: torch intra-op threads while training (two threads on this 2-core class of machine
        ran ~40x slower than one); restored afterwards.
    seed: drives the split, the initial weights and the batches.
    """

    steps: int = 1000
    batch_size: int = 256
    lr: float = 2e-3
    warmup_steps: int = 50
    final_lr_fraction: float = 0.05
    weight_decay: float = 1e-4
    empty_fraction: float = 0.1
    contact_threshold_n: float = 1e-4
    val_fraction: float = 0.1
    eval_every: int = 100
    max_eval_maps: int = 2048
    torch_threads: int = 1
    seed: int = field(default=0, metadata={DERIVED: "the stage derives it from params.yaml's top-level seed"})

    def __post_init__(self) -> None:
        for key in ("steps", "batch_size", "eval_every", "max_eval_maps", "torch_threads"):
            if getattr(self, key) < 1:
                raise ConfigError(f"tactile_ae.{key} must be >= 1, got {getattr(self, key)}")
        if not 0.0 <= self.empty_fraction < 1.0:
            raise ConfigError(f"tactile_ae.empty_fraction must be in [0, 1), got {self.empty_fraction}")
        if self.lr <= 0 or not 0 <= self.final_lr_fraction <= 1 or self.warmup_steps < 0:
            raise ConfigError("tactile_ae: need lr > 0, 0 <= final_lr_fraction <= 1, warmup_steps >= 0")


@dataclass(frozen=True)
class LSTMHandConfig:
    """Shape of the LSTM hand policy.

    window: frames of x_t the policy reads, the newest last (10 = 1/3 s at 30 Hz). At episode start the
        window is padded by repeating the first frame, in training and at rollout alike.
    hidden_size: LSTM hidden and cell size. num_layers: stacked LSTM layers.
    head_hidden: width of the MLP head (hidden -> head_hidden -> GELU -> 12) on the last step's output;
        0 = a linear head.
    dropout: between stacked LSTM layers (only with num_layers > 1).
    """

    window: int = 10
    hidden_size: int = 128
    num_layers: int = 1
    head_hidden: int = 128
    dropout: float = 0.0

    def __post_init__(self) -> None:
        for key in ("window", "hidden_size", "num_layers"):
            if getattr(self, key) < 1:
                raise ConfigError(f"lstm_hand.{key} must be >= 1, got {getattr(self, key)}")
        if self.head_hidden < 0 or not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"lstm_hand: need head_hidden >= 0 and 0 <= dropout < 1, got {self}")


@dataclass(frozen=True)
class LSTMHandTrainConfig:
    """How the LSTM hand policy is trained. One sample is the window ending at one frame.

    epochs: passes over the training windows. batch_size: windows per step.
    lr: AdamW peak learning rate, reached after warmup_steps of linear warmup, then a cosine decay to
        lr * final_lr_fraction at the last step. weight_decay: AdamW weight decay.
    grad_clip_norm: gradients are clipped to this global norm (LSTMs spike early); 0 = no clipping.
    val_fraction: share of episodes held out, as whole episodes.
    torch_threads: torch intra-op threads while training (two threads on this 2-core class of machine
        ran ~40x slower than one); restored afterwards.
    seed: drives the split, the initial weights and the batch order.
    """

    epochs: int = 20
    batch_size: int = 256
    lr: float = 2e-3
    warmup_steps: int = 50
    final_lr_fraction: float = 0.05
    weight_decay: float = 1e-4
    grad_clip_norm: float = 1.0
    val_fraction: float = 0.1
    torch_threads: int = 1
    seed: int = field(default=0, metadata={DERIVED: "the stage derives it from params.yaml's top-level seed"})

    def __post_init__(self) -> None:
        for key in ("epochs", "batch_size", "torch_threads"):
            if getattr(self, key) < 1:
                raise ConfigError(f"lstm_hand.{key} must be >= 1, got {getattr(self, key)}")
        if (
            self.lr <= 0
            or not 0 <= self.final_lr_fraction <= 1
            or self.warmup_steps < 0
            or self.grad_clip_norm < 0
        ):
            raise ConfigError(
                "lstm_hand: need lr > 0, 0 <= final_lr_fraction <= 1, warmup_steps >= 0, grad_clip_norm >= 0"
            )

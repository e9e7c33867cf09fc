"""DexVLA's configuration: which inputs it sees, its sizes, the flow-matching recipe, the enhancement and training presets."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION

from pipeline.errors import ConfigError

from .features import (
    TACTILE_INPUTS,
    TACTILE_ROUTINGS,
    ArmHandSplit,
    InputSelection,
    MissingFeatureError,
    select_inputs,
)
from .language import InstructionTokenizer

TRAIN_AUTOCAST = ("off", "bf16", "auto")


@PreTrainedConfig.register_subclass("dexvla")
@dataclass
class DexVLAConfig(PreTrainedConfig):
    """A compact pi0-style flow-matching VLA with tactile inputs and Arm-Hand Feature Enhancement.

    One policy class serves as DexGrasp-VLA (hand only) and as the end-to-end arm-hand policy pi_uni;
    the paper's ablations are configs of it (see docs/policy.md).

    Inputs (what it sees):
        cameras: camera names read as `observation.images.<name>`; None = every camera in the dataset.
            Each camera gets its own CNN encoder. [] = no vision.
        use_language: tokenise the `task` instruction with the shipped vocabulary and embed it.
        use_state: read `observation.state` (arm joints then hand joints, or hand joints only).
        extra_state: more 1-D observation features, each projected to a token of its own (new weights in
            an SFT from a base without them), e.g. `observation.ee_command_offset`: how far the arm's
            command leads its measured pose, which an end-effector-increment policy needs (docs/pi_uni.md).
        tactile: "none", "force" (f^{tac-f}, `observation.tactile.force` (5, 3)) or "force_spatial"
            (f^{tac-f} + f^{tac-s}, adds `observation.tactile.latent` (5, 128)). The raw taxels are never read.
        tactile_routing: "uniform" (tactile tokens fused like any token: the paper's variant) or
            "phase_gated" (a learned gate from state and force scales attention to tactile tokens).
        tactile_gate_hidden_dim / tactile_gate_init_logit: size of the gate MLP; its initial logit (0 = g 0.5).
        tokenizer_max_length: instruction tokens kept (BOS/EOS included); longer instructions are cut.
        language_vocab_size: set from the shipped vocabulary when None; fixed in saved checkpoints.

    Vision:
        vision_channels: output channels of each camera encoder's conv layers: a 4x4 stride-4 stem, then
            3x3 stride-2 convs.
        vision_token_grid: (rows, cols) of the pooled feature map; rows * cols tokens per camera.
        vision_keypoints: K > 0 adds one token per camera of K spatial-softmax keypoints (expected image
            coordinates of learned features, vision.SpatialSoftmax): where things are, not only what.
        image_shift_px / image_color_jitter: training-time random shift (pixels) and brightness/contrast jitter.

    Trunk and action expert:
        dim_model, n_heads, n_trunk_layers, dim_feedforward: the transformer producing z_share.
        dim_expert, n_expert_layers, expert_dim_feedforward: the flow-matching action expert.
        dropout: dropout in attention, MLPs and residuals.
        chunk_size: H, actions predicted per chunk. n_action_steps: n, actions executed before replanning.
        num_inference_steps: K, Euler steps from noise to actions.
        time_sampling_*: t ~ Beta(alpha, beta) * scale + offset (openpi's values); min/max_period: time embedding.

    Arm-Hand Feature Enhancement:
        feature_enhancement: off = pi_uni-origin, on = pi_uni-enhance.
        enhancement_lambda: lambda in L_total = L_main + lambda (L_hand + L_arm) (the paper gives no value).
        enhancement_hidden_dim: hidden width of E_arm, E_hand and the auxiliary heads.
        action_feature_names: names of the action dims; `arm.*` / `hand.*` give the split. Filled from the
            dataset by make_policy and by pipeline.policies.train.

    Training speed (docs/policy.md, "Training speed"):
        freeze_vision: the camera encoders are frozen (no gradient, not in the optimiser); the trunk,
            tactile routing, language/state/tactile encoders, enhancement and action expert train.
            pipeline.policies.train then computes each frame's image tokens once (per dataset version x
            encoder weights) and trains on them instead of images: the SFT path.
        vision_token_views: views cached per frame under freeze_vision: view 0 is the recorded frame,
            views 1.. the training augmentation (random shift, colour jitter) drawn once from the seed;
            a training sample reads one view at random, validation view 0. 1 = no augmentation.
        train_autocast: "off", "bf16" (forward under bfloat16 autocast in training) or "auto" (bf16
            where the CPU has bf16 units, AVX512-BF16 or AMX; off elsewhere). Inference stays float32.

    Embodiments (pi0's padding; docs/policy.md, "The base model"):
        padded_dim: 0 = state and action have the dataset's own dims; else the width of the layout every
            embodiment shares, [arm joints | hand joints] (18 = UR3e 6 + Xhand 12): the state is
            zero-padded into it before the state projection, the action expert predicts all of it, the
            loss and the returned actions cover this embodiment's dims only. The base model and its
            fine-tunes share it, so the state projection and the expert's action layers carry over.
        embodiment_offset: where this embodiment's dims start in that layout: 0 for arm-hand (arm first),
            6 for a hand alone (the arm's slots stay zero).
        allow_missing_cameras: a batch may lack some of the configured cameras (pi0's image mask: a
            camera an embodiment does not have gives no tokens). For multi-embodiment pretraining.

    Training presets (used by lerobot-train and pipeline.policies.train): optimizer_*, scheduler_*.
    """

    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,  # images stay in [0, 1]; augmentation works in pixel units
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # Inputs.
    cameras: list[str] | None = None
    use_language: bool = True
    use_state: bool = True
    extra_state: list[str] = field(default_factory=list)
    tactile: str = "none"
    tactile_routing: str = "uniform"
    tactile_gate_hidden_dim: int = 64
    tactile_gate_init_logit: float = 0.0
    tokenizer_max_length: int = 16
    language_vocab_size: int | None = None

    # Vision.
    vision_channels: list[int] = field(default_factory=lambda: [32, 64, 64])
    vision_token_grid: list[int] = field(default_factory=lambda: [2, 3])
    vision_keypoints: int = 0
    image_shift_px: int = 4
    image_color_jitter: float = 0.1

    # Trunk (z_share) and action expert.
    dim_model: int = 128
    n_heads: int = 4
    n_trunk_layers: int = 3
    dim_feedforward: int = 256
    dim_expert: int = 96
    n_expert_layers: int = 2
    expert_dim_feedforward: int = 192
    dropout: float = 0.05

    # Flow matching over action chunks.
    chunk_size: int = 16
    n_action_steps: int = 8
    num_inference_steps: int = 10
    time_sampling_beta_alpha: float = 1.5
    time_sampling_beta_beta: float = 1.0
    time_sampling_scale: float = 0.999
    time_sampling_offset: float = 0.001
    min_period: float = 4e-3
    max_period: float = 4.0

    # Arm-Hand Feature Enhancement.
    feature_enhancement: bool = False
    enhancement_lambda: float = 0.2
    enhancement_hidden_dim: int = 256
    action_feature_names: list[str] | None = None

    # Embodiments.
    padded_dim: int = 0
    embodiment_offset: int = 0
    allow_missing_cameras: bool = False

    # Training speed.
    freeze_vision: bool = False
    vision_token_views: int = 4
    train_autocast: str = "off"

    # Training presets.
    optimizer_lr: float = 3e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.95)
    optimizer_weight_decay: float = 1e-4
    optimizer_grad_clip_norm: float = 1.0
    scheduler_warmup_steps: int = 200
    scheduler_decay_steps: int = 20_000
    scheduler_decay_lr: float = 3e-5

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_obs_steps != 1:
            raise ConfigError(f"DexVLA reads one observation step; got n_obs_steps={self.n_obs_steps}")
        if not 1 <= self.n_action_steps <= self.chunk_size:
            raise ConfigError(
                f"n_action_steps={self.n_action_steps} must be in [1, chunk_size={self.chunk_size}]"
            )
        if self.num_inference_steps < 1:
            raise ConfigError(f"num_inference_steps={self.num_inference_steps} must be >= 1")
        if self.tactile not in TACTILE_INPUTS:
            raise ConfigError(f"tactile={self.tactile!r}; choose one of {TACTILE_INPUTS}")
        if self.tactile_routing not in TACTILE_ROUTINGS:
            raise ConfigError(f"tactile_routing={self.tactile_routing!r}; choose one of {TACTILE_ROUTINGS}")
        for name, dim, heads in (
            ("dim_model", self.dim_model, self.n_heads),
            ("dim_expert", self.dim_expert, self.n_heads),
        ):
            if dim % heads or dim % 2:
                raise ConfigError(f"{name}={dim} must be even and divisible by n_heads={heads}")
        if len(self.vision_token_grid) != 2 or not self.vision_channels:
            raise ConfigError("vision_token_grid must be [rows, cols] and vision_channels non-empty")
        if self.vision_keypoints < 0:
            raise ConfigError(f"vision_keypoints={self.vision_keypoints} must be >= 0 (0 = none)")
        if self.enhancement_lambda < 0:
            raise ConfigError(f"enhancement_lambda={self.enhancement_lambda} must be >= 0")
        if self.vision_token_views < 1:
            raise ConfigError(f"vision_token_views={self.vision_token_views} must be >= 1 (view 0 is the recorded frame)")
        if self.train_autocast not in TRAIN_AUTOCAST:
            raise ConfigError(f"train_autocast={self.train_autocast!r}; choose one of {TRAIN_AUTOCAST}")
        if self.padded_dim < 0 or self.embodiment_offset < 0 or (self.embodiment_offset and not self.padded_dim):
            raise ConfigError(
                f"padded_dim={self.padded_dim}, embodiment_offset={self.embodiment_offset}: both >= 0, and an offset needs a padded_dim"
            )
        if self.tokenizer_max_length < 2:
            raise ConfigError("tokenizer_max_length must leave room for BOS and EOS (>= 2)")
        if self.language_vocab_size is None:
            self.language_vocab_size = InstructionTokenizer.shipped().vocab_size

    # LeRobot's policy interface.
    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig:
        return CosineDecayWithWarmupSchedulerConfig(
            peak_lr=self.optimizer_lr,
            decay_lr=self.scheduler_decay_lr,
            num_warmup_steps=self.scheduler_warmup_steps,
            num_decay_steps=self.scheduler_decay_steps,
        )

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None

    def validate_features(self) -> None:
        """Check the configured inputs against `input_features` and keep only those the policy reads.

        Raises MissingFeatureError naming the key when a configured feature is absent.
        """
        if not self.input_features:
            raise MissingFeatureError(
                "DexVLA config has no input_features; build the policy with lerobot's make_policy(cfg, ds_meta) "
                "or pipeline.policies.train, which fill them from the dataset"
            )
        if ACTION not in (self.output_features or {}):
            raise MissingFeatureError(
                f"DexVLA needs an {ACTION!r} output feature; got {list(self.output_features or {})}"
            )
        selection = self.inputs
        self.input_features = {k: self.input_features[k] for k in selection.keys}
        if self.feature_enhancement:
            ArmHandSplit.from_names(self.action_feature_names, self.action_dim)
        if self.padded_dim:
            state = self.inputs.state_key
            dims = {"action": self.action_dim} | ({state: int(self.input_features[state].shape[0])} if state else {})
            for key, dim in dims.items():
                if self.embodiment_offset + dim > self.padded_dim:
                    raise ConfigError(
                        f"{key!r} has {dim} dims; from embodiment_offset={self.embodiment_offset} they do not fit padded_dim={self.padded_dim}"
                    )

    # Derived views.
    @property
    def inputs(self) -> InputSelection:
        return select_inputs(
            self.input_features or {}, self.cameras, self.use_state, self.tactile, self.use_language, self.extra_state
        )

    @property
    def action_dim(self) -> int:
        return int(self.output_features[ACTION].shape[0])

    @property
    def arm_hand_split(self) -> ArmHandSplit:
        return ArmHandSplit.from_names(self.action_feature_names, self.action_dim)

    @property
    def image_feature_keys(self) -> list[str]:
        return [k for k, ft in (self.input_features or {}).items() if ft.type is FeatureType.VISUAL]

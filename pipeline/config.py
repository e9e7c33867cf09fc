"""Typed, frozen views of params.yaml: one dataclass per section, each validated when built.

Pure dataclasses with no project imports but the errors: every layer may read them. Loading a
params file strictly (unknown key, missing key or wrong type = an error naming file, key and type)
is `pipeline.params`. Defaults exist for building configs in code and tests; the params file must
still list every key.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import asdict, dataclass, field
from datetime import datetime, timedelta
from typing import Any, Literal, TypeVar

from pipeline.errors import ConfigError

T = TypeVar("T")

# A field with this metadata key is not read from params.yaml (pipeline/params.py rejects it there).
DERIVED = "derived"
Range = tuple[float, float]


def _check(ok: bool, key: str, expected: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"key '{key}': {expected}, got {value!r}")


def _check_ranges(cfg: Any, section: str, prefix: str = "") -> None:
    """Every (low, high) tuple field of `cfg` (whose name starts with `prefix`) has low <= high."""
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if f.name.startswith(prefix) and isinstance(value, tuple) and len(value) == 2:
            _check(value[0] <= value[1], f"{section}.{f.name}", "must be [low, high] with low <= high", value)


def _group(cfg: Any, prefix: str) -> dict[str, Any]:
    """The fields of `cfg` named `<prefix>_<key>`, keyed by `<key>`."""
    return {f.name.removeprefix(prefix + "_"): getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name.startswith(prefix + "_")}


# ---------------------------------------------------------------- sections


@dataclass(frozen=True)
class SimConfig:
    """The simulated world: timing, rendering and sensing switches."""

    control_hz: float = 30.0  # control and recording rate (the paper's 30 Hz)
    substeps: int = 16  # physics steps per control tick; timestep = 1 / (control_hz * substeps)
    image_height: int = 96
    image_width: int = 128
    cameras: tuple[str, ...] = ("scene_left", "scene_right", "wrist")
    render: bool = False  # render camera images into observations
    tactile: bool = True  # compute the (5, 10, 12, 3) taxel map each tick
    shadows: bool = False
    hand: str = "xhand"  # which hand model (see pipeline/sim/hands)

    def __post_init__(self) -> None:
        _check(self.control_hz > 0, "sim.control_hz", "must be > 0", self.control_hz)
        _check(self.substeps >= 1, "sim.substeps", "must be >= 1", self.substeps)
        _check(self.image_height >= 16, "sim.image_height", "must be >= 16", self.image_height)
        _check(self.image_width >= 16, "sim.image_width", "must be >= 16", self.image_width)

    @property
    def timestep(self) -> float:
        return 1.0 / (self.control_hz * self.substeps)


@dataclass(frozen=True)
class ObjectsConfig:
    """The procedural object catalog and its splits."""

    n_hand_train: int = 60
    n_arm_train: int = 20
    n_unseen: int = 30
    size_range_m: tuple[float, float] = (0.03, 0.12)  # largest dimension
    mass_range_kg: tuple[float, float] = (0.02, 0.5)
    friction_range: tuple[float, float] = (0.4, 1.2)

    def __post_init__(self) -> None:
        for key in ("n_hand_train", "n_arm_train", "n_unseen"):
            _check(getattr(self, key) >= 1, f"objects.{key}", "must be >= 1", getattr(self, key))
        for key in ("size_range_m", "mass_range_kg", "friction_range"):
            lo, hi = getattr(self, key)
            _check(0 < lo < hi, f"objects.{key}", "must be [low, high] with 0 < low < high", (lo, hi))


@dataclass(frozen=True)
class GraspCheckConfig:
    """The scripted handheld grasp check run over the whole catalog."""

    lift_m: float = 0.10
    hold_s: float = 2.0
    close_s: float = 1.0
    held_min_lift_m: float = 0.08  # object must end at least this far above where it started
    max_objects: int = 0  # 0 = every object in the catalog
    workers: int = 0  # 0 = one per core



@dataclass(frozen=True)
class HandDemosConfig:
    """The `hand_demos` collection: force-adaptive controller and simulated hand-teleop demos.

    Every range is [low, high] and is sampled uniformly per episode from the project seed.
    """

    n_controller: int = 68  # the paper's 68 parameterised force-adaptive demonstrations
    n_teleop: int = 150  # the paper's 150 hand-teleoperation demonstrations
    split: str = "hand_train"
    workers: int = 0  # 0 = one per core
    # force-adaptive controller q_c = q_m + q0 exp(-k f_z) (pipeline/control/force_adaptive.py)
    controller_q0: Range = (0.6, 1.1)
    controller_k: Range = (0.02, 0.08)
    controller_finger_scale: Range = (0.85, 1.15)
    controller_thumb_lag_s: Range = (0.0, 0.3)
    # simulated hand teleoperation (pipeline/teleop/hand_teleop.py)
    teleop_reaction_delay_s: Range = (0.1, 0.4)
    teleop_close_s: Range = (0.4, 1.0)
    teleop_closure: Range = (0.55, 1.0)
    teleop_finger_variation: Range = (-0.15, 0.1)
    teleop_thumb_lag_s: Range = (0.0, 0.25)
    teleop_tracking_noise_rad: Range = (0.005, 0.03)
    teleop_tremor_rad: Range = (0.0, 0.03)
    teleop_tremor_hz: Range = (4.0, 10.0)
    # simulated handheld operator (pipeline/teleop/handheld_operator.py)
    operator_approach_s: Range = (0.8, 1.6)
    operator_approach_tilt_deg: Range = (0.0, 45.0)
    operator_grasp_wait_s: Range = (0.8, 1.5)
    operator_reaction_delay_s: Range = (0.15, 0.4)
    operator_position_error_m: Range = (-0.006, 0.006)
    operator_tremor_m: Range = (0.0005, 0.002)
    operator_tremor_hz: Range = (6.0, 11.0)

    def __post_init__(self) -> None:
        _check(self.n_controller >= 0 and self.n_teleop >= 0, "hand_demos.n_controller/n_teleop", "must be >= 0", (self.n_controller, self.n_teleop))
        _check_ranges(self, "hand_demos")

    def ranges(self, prefix: str) -> dict[str, Range]:
        """The ranges of one group ('controller', 'teleop', 'operator') without the prefix."""
        return _group(self, prefix)


@dataclass(frozen=True)
class HandVLADemosConfig:
    """The `hand_vla_demos` collection: the LSTM expert grasps in handheld clutter, approach included.

    Each of the split's objects (or `n_objects` of them in a seeded choice; 0 = all) is the target of
    a seeded sequence of attempts, run in rounds until it has `successes_per_object` successes or has
    used `max_attempts_per_object`. A scene holds `clutter_objects` [low, high] objects, the target
    included, from the same split. The simulated operator's ranges are hand_demos' `operator_*`.
    """

    split: str = "hand_train"
    n_objects: int = 0  # 0 = every object of the split (the paper's 60)
    successes_per_object: int = 3  # the paper's 180 successful grasps over 60 objects
    max_attempts_per_object: int = 10
    clutter_objects: tuple[int, int] = (3, 6)
    episodes: Literal["successful", "all"] = "successful"  # which attempts the dataset holds (every outcome is reported)
    workers: int = 0  # 0 = one per core

    def __post_init__(self) -> None:
        _check(self.n_objects >= 0, "hand_vla_demos.n_objects", "must be >= 0 (0 = every object of the split)", self.n_objects)
        _check(self.successes_per_object >= 1, "hand_vla_demos.successes_per_object", "must be >= 1", self.successes_per_object)
        _check(self.max_attempts_per_object >= self.successes_per_object, "hand_vla_demos.max_attempts_per_object",
               f"must be >= successes_per_object ({self.successes_per_object})", self.max_attempts_per_object)  # fmt: skip
        lo, hi = self.clutter_objects
        _check(2 <= lo <= hi <= 8, "hand_vla_demos.clutter_objects", "must be [low, high] within the clutter scene's 2..8", self.clutter_objects)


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


@dataclass(frozen=True)
class TactileAEStageConfig:
    """The `tactile_ae` stage: the fingertip autoencoder (model size and training)."""

    model: TactileAEConfig = field(default_factory=TactileAEConfig)
    train: TactileAETrainConfig = field(default_factory=TactileAETrainConfig)


@dataclass(frozen=True)
class LSTMHandStageConfig:
    """The `lstm_hand` stage: the vision-free LSTM hand policy trained by behaviour cloning."""

    episodes: Literal["successful", "all"] = "successful"  # which hand_demos episodes to imitate
    model: LSTMHandConfig = field(default_factory=LSTMHandConfig)
    train: LSTMHandTrainConfig = field(default_factory=LSTMHandTrainConfig)


@dataclass(frozen=True)
class LSTMHandEvalConfig:
    """The `lstm_hand_eval` stage: closed-loop handheld grasps, same trials for every controller."""

    trials_per_split: int = 50
    splits: tuple[str, ...] = ("hand_train", "unseen")
    workers: int = 0

    def __post_init__(self) -> None:
        _check(self.trials_per_split >= 1, "lstm_hand_eval.trials_per_split", "must be >= 1", self.trials_per_split)


TACTILE_VARIANTS = ("none", "force", "force_spatial")  # DexGrasp-VLA's tactile inputs (hand_vla.variants)
SCRATCH_SUFFIX = "_scratch"  # a hand_vla variant trained from random weights, whatever hand_vla.init says
FULL_SUFFIX = "_full"  # a hand_vla variant fine-tuned from the base with everything trainable (full fine-tuning, fp32)


@dataclass(frozen=True)
class BaseDataConfig:
    """The `base_data` corpus the base model pretrains on: scripted experts in simulation, per hand of `hands`.

    handheld_episodes[i] grasps with hand i: the simulated handheld operator brings the hand to the
    target (approach recorded, wrist camera) and the force-adaptive controller closes it; a scene is
    `single` or, with probability `clutter_fraction`, a clutter of `clutter_objects` objects.
    arm_episodes[i] pick-and-place sessions with hand i in arm mode: the simulated VR operator drives
    the arm, the force-adaptive copilot the hand; the target's placement cycles through `placements`.
    Objects: hand_train and `procedural_objects` plain shapes outside the catalog (a target is one of
    them with probability `procedural_fraction`), never arm_train or unseen. The dataset of each
    embodiment keeps its successful episodes (`episodes: all`: every one, labelled).
    """

    hands: tuple[str, ...] = ("xhand", "coupled6")
    handheld_episodes: tuple[int, ...] = (200, 100)
    arm_episodes: tuple[int, ...] = (100, 0)  # coupled6 in arm mode: its copilot placed 0 of 8 sessions
    procedural_objects: int = 40
    procedural_fraction: float = 0.3
    clutter_fraction: float = 0.5
    clutter_objects: tuple[int, int] = (3, 6)
    placements: tuple[str, ...] = ("default", "corner", "orientation")
    arm_max_time_s: float = 30.0
    episodes: Literal["successful", "all"] = "successful"  # which episodes the datasets hold (every outcome is reported)
    workers: int = 0

    def __post_init__(self) -> None:
        n = len(self.hands)
        _check(n >= 1 and len(set(self.hands)) == n, "base_data.hands", "must name at least one hand, each once", self.hands)
        for key in ("handheld_episodes", "arm_episodes"):
            v = getattr(self, key)
            _check(len(v) == n and all(e >= 0 for e in v), f"base_data.{key}", f"must give one count >= 0 per hand ({n})", v)
        _check(self.arm_episodes[0] >= 1, "base_data.arm_episodes", "the first hand needs arm episodes: the base's layout is that arm-hand policy", self.arm_episodes)
        _check(self.procedural_objects >= 0, "base_data.procedural_objects", "must be >= 0", self.procedural_objects)
        for key in ("procedural_fraction", "clutter_fraction"):
            _check(0.0 <= getattr(self, key) <= 1.0, f"base_data.{key}", "must be in [0, 1]", getattr(self, key))
        lo, hi = self.clutter_objects
        _check(2 <= lo <= hi <= 8, "base_data.clutter_objects", "must be [low, high] within the clutter scene's 2..8", self.clutter_objects)
        _check(bool(self.placements) and all(p in ("default", "corner", "orientation") for p in self.placements),
               "base_data.placements", "each must be default, corner or orientation", self.placements)  # fmt: skip
        _check(self.arm_max_time_s > 0, "base_data.arm_max_time_s", "must be > 0", self.arm_max_time_s)


@dataclass(frozen=True)
class BaseModelConfig:
    """The `base_model` stage: DexVLA pretrained on every base_data embodiment (pipeline/policies/pretrain.py).

    The policy's sizes are DexVLAConfig's defaults; it reads every camera, language and state, no
    tactile. The camera encoders train (this is the model whose vision the fine-tunes freeze).
    """

    steps: int = 3000
    batch_size: int = 32
    lr: float = 3e-4
    val_fraction: float = 0.1
    eval_every: int = 250
    train_autocast: Literal["off", "bf16", "auto"] = "auto"
    torch_threads: int = 2

    def __post_init__(self) -> None:
        _check(self.steps >= 1 and self.batch_size >= 1 and self.eval_every >= 1, "base_model.steps/batch_size/eval_every",
               "must be >= 1", (self.steps, self.batch_size, self.eval_every))  # fmt: skip
        _check(0.0 <= self.val_fraction < 0.5, "base_model.val_fraction", "must be in [0, 0.5)", self.val_fraction)


@dataclass(frozen=True)
class HandVLAConfig:
    """The `hand_vla` stage: DexGrasp-VLA variants trained on data/hand_vla_features, one per `variants`
    entry (the DVC foreach), with the same data, seed, steps and selection rule: the checkpoint with
    the best validation loss on `val_episodes` held-out episodes is kept, not the last one.

    A variant is its tactile input (none, force, force_spatial), initialised as `init` says: `base`
    (SFT from models/base_model: frozen camera encoder with cached image tokens when `freeze_vision`,
    bf16 autocast where the CPU has it) or `scratch` (random weights, everything trains, fp32).
    Suffixes, for the comparisons at the same steps and batch: `_scratch` (force_spatial_scratch) trains
    that input from random weights whatever `init` says; `_full` fine-tunes it from the base with
    everything trainable in fp32 (full fine-tuning, against which the SFT path is measured).
    The policy's sizes are DexVLAConfig's defaults (docs/policy.md); `dropout` replaces its 0.05 in every
    variant (0: measured no different in success or validation loss and 1.2-1.6x faster per step,
    reports/bench/dropout.json, docs/dag_budget.md).
    """

    variants: tuple[str, ...] = ("none", "force", "force_spatial", "force_spatial_scratch", "force_spatial_full")
    init: Literal["scratch", "base"] = "base"
    steps: int = 2000
    batch_size: int = 32
    lr: float = 3e-4
    val_episodes: int = 17
    eval_every: int = 100
    freeze_vision: bool = True
    dropout: float = 0.0
    torch_threads: int = 2

    def __post_init__(self) -> None:
        for v in self.variants:
            _check(v.removesuffix(SCRATCH_SUFFIX).removesuffix(FULL_SUFFIX) in TACTILE_VARIANTS, "hand_vla.variants",
                   f"each must be one of {TACTILE_VARIANTS}, optionally with the suffix {SCRATCH_SUFFIX} or {FULL_SUFFIX}", v)  # fmt: skip
        _check(len(set(self.variants)) == len(self.variants), "hand_vla.variants", "must not repeat", self.variants)
        _check(self.steps >= 1 and self.batch_size >= 1 and self.eval_every >= 1, "hand_vla.steps/batch_size/eval_every", "must be >= 1",
               (self.steps, self.batch_size, self.eval_every))  # fmt: skip
        _check(0.0 <= self.dropout < 1.0, "hand_vla.dropout", "must be in [0, 1)", self.dropout)
        _check(self.val_episodes >= 1, "hand_vla.val_episodes", "must be >= 1 (the selection rule needs held-out episodes)", self.val_episodes)
        _check(not (self.freeze_vision and self.init == "scratch"), "hand_vla.freeze_vision",
               "a frozen random vision encoder learns nothing: use it with init: base", self.freeze_vision)  # fmt: skip

    def variant(self, name: str) -> tuple[str, str, bool]:
        """(tactile input, init, SFT path: frozen vision + bf16) of variant `name`:
        `force_spatial_scratch` -> ("force_spatial", "scratch", False), `force_full` -> ("force", "base", False)."""
        if name.endswith(SCRATCH_SUFFIX):
            return name.removesuffix(SCRATCH_SUFFIX), "scratch", False
        if name.endswith(FULL_SUFFIX):
            return name.removesuffix(FULL_SUFFIX), "base", False
        return name, self.init, self.init == "base" and self.freeze_vision


ARM_ACTION_SPACES = ("joint_abs", "joint_delta", "ee_delta")  # pipeline/control/action_space.py


@dataclass(frozen=True)
class PiUniConfig:
    """pi_uni: the end-to-end arm-hand VLA, one model per `variants` entry (the DVC foreach; the named
    configs are pipeline/policies/pi_uni.py's VARIANTS), each SFT from models/base_model on the same
    data (data/pi_uni_data: sa_demos' shared-autonomy sessions, the arm's action in `action_space`), seed,
    steps and batch. `enhancement_lambda` is lambda in L_main + lambda (L_hand + L_arm) of the enhanced
    variants (the paper gives none). A checkpoint is chosen by rollouts, not validation loss: every
    `eval_every` steps from `select_from` on, `select_trials` closed-loop pick-and-place trials on arm_train
    objects with seeds of their own (disjoint from collection and evaluation) score it, and the best
    placement count wins (ties: the later step).
    """

    variants: tuple[str, ...] = ("uni_origin", "uni_enhance")
    action_space: Literal["joint_abs", "joint_delta", "ee_delta"] = "ee_delta"
    enhancement_lambda: float = 0.2
    steps: int = 3000
    batch_size: int = 32
    lr: float = 3e-4
    dropout: float = 0.0
    val_episodes: int = 10  # held out for the curve's validation loss (not the selection rule)
    eval_every: int = 250
    select_from: int = 1500  # first step whose checkpoint is checked in closed loop
    select_trials: int = 20
    select_max_time_s: float = 30.0
    freeze_vision: bool = True
    vision_keypoints: int = 0  # K > 0: a spatial-softmax keypoint token per camera (new, so it needs freeze_vision false)
    workers: int = 0  # the closed-loop selection's workers
    torch_threads: int = 2

    def __post_init__(self) -> None:
        _check(len(self.variants) >= 1 and len(set(self.variants)) == len(self.variants), "pi_uni.variants", "must be distinct names", self.variants)
        _check(self.steps >= 1 and self.batch_size >= 1 and self.eval_every >= 1, "pi_uni.steps/batch_size/eval_every", "must be >= 1",
               (self.steps, self.batch_size, self.eval_every))  # fmt: skip
        _check(0 <= self.select_from <= self.steps, "pi_uni.select_from", f"must be in [0, steps={self.steps}]", self.select_from)
        _check(self.select_trials >= 1 and self.select_max_time_s > 0, "pi_uni.select_trials", "must be >= 1 (and select_max_time_s > 0)", self.select_trials)
        _check(self.enhancement_lambda >= 0, "pi_uni.enhancement_lambda", "must be >= 0", self.enhancement_lambda)
        _check(0.0 <= self.dropout < 1.0, "pi_uni.dropout", "must be in [0, 1)", self.dropout)
        _check(self.val_episodes >= 1, "pi_uni.val_episodes", "must be >= 1", self.val_episodes)
        _check(self.vision_keypoints >= 0, "pi_uni.vision_keypoints", "must be >= 0 (0 = none)", self.vision_keypoints)
        _check(not (self.vision_keypoints and self.freeze_vision), "pi_uni.vision_keypoints",
               "the keypoint head is new (the base has none): a frozen random head learns nothing, set freeze_vision: false", self.vision_keypoints)  # fmt: skip


@dataclass(frozen=True)
class PiUniPrivilegedConfig:
    """The privileged-state reference of pi_uni (pipeline/policies/state_policy.py): an MLP from relative,
    current simulator state (the object and the target region from the hand, the object's size, the hand's
    joints and efforts, the arm's command lead) to chunks of [arm (in each action space) | hand] actions,
    trained on the same sessions as pi_uni, no camera. It separates learning the task from learning to see
    it. One model per `action_spaces` entry, each checked on `check_trials` closed-loop trials on arm_train
    objects with seeds of their own: the report's action-space comparison; `pi_uni.action_space`'s is the
    reference pi_uni_eval runs.
    """

    action_spaces: tuple[str, ...] = ARM_ACTION_SPACES
    hidden: int = 512
    layers: int = 3
    chunk: int = 16
    n_action_steps: int = 8
    steps: int = 3000
    batch_size: int = 256
    lr: float = 1e-3
    check_trials: int = 40
    max_time_s: float = 30.0
    workers: int = 0
    torch_threads: int = 2

    def __post_init__(self) -> None:
        _check(set(self.action_spaces) <= set(ARM_ACTION_SPACES) and len(self.action_spaces) >= 1, "pi_uni_privileged.action_spaces",
               f"must list some of {ARM_ACTION_SPACES}", self.action_spaces)  # fmt: skip
        _check(1 <= self.n_action_steps <= self.chunk, "pi_uni_privileged.n_action_steps", f"must be in [1, chunk={self.chunk}]", self.n_action_steps)
        _check(self.steps >= 1 and self.batch_size >= 1 and self.check_trials >= 1, "pi_uni_privileged.steps/batch_size/check_trials",
               "must be >= 1", (self.steps, self.batch_size, self.check_trials))  # fmt: skip


@dataclass(frozen=True)
class PiUniEvalConfig:
    """The evaluation plan of pi_uni (docs/pi_uni.md), fixed before any result: pick-and-place trials per
    (split, count), cycling each split's objects in a seeded order, identical scenes for every policy,
    seeds of their own. Camera occlusion: `occlusion_cameras` go black from `occlusion_delay_s` after
    the grasp starts (the first tick the hand's command leaves the open pose) to the end, on
    `occlusion_trials` further trials per split, for the pi_uni variants.
    """

    trials: tuple[tuple[str, int], ...] = (("arm_train", 80), ("unseen", 120))
    occlusion_trials: tuple[tuple[str, int], ...] = (("arm_train", 40), ("unseen", 60))
    occlusion_cameras: tuple[str, ...] = ("scene_left", "scene_right")
    occlusion_delay_s: float = 0.0
    max_time_s: float = 30.0
    workers: int = 0

    def __post_init__(self) -> None:
        for key in ("trials", "occlusion_trials"):
            _check(all(n >= 1 for _, n in getattr(self, key)), f"pi_uni_eval.{key}", "must be [split, count >= 1] pairs", getattr(self, key))
        _check(self.max_time_s > 0 and self.occlusion_delay_s >= 0, "pi_uni_eval.max_time_s", "must be > 0 (occlusion_delay_s >= 0)",
               (self.max_time_s, self.occlusion_delay_s))  # fmt: skip


@dataclass(frozen=True)
class HandVLAEvalConfig:
    """The `hand_vla_eval` plan (docs/hand_vla_eval.md): trial counts, fixed before any result, and
    the occlusion protocol. Every policy gets the same trials (scene, objects, operator, seeds).

    Clutter: `clutter_trials` per split, cycling over the split's objects in a seeded order, each
    scene holding `clutter_objects` objects (target included) from the same split. Occlusion: the
    clock starts at the pre-grasp; `visible_s` with images, then `occluded_s` with every image the
    policy reads blacked out, while the operator lifts, carries, rolls (about the fingers' axis) and shakes the hand and a
    downward pull of `load_fraction` times the object's weight acts on it from `load_start_s`.
    """

    clutter_trials: tuple[tuple[str, int], ...] = (("hand_train", 120), ("unseen", 90))
    clutter_objects: tuple[int, int] = (3, 6)
    occlusion_split: str = "hand_train"
    occlusion_trials: int = 180
    visible_s: float = 3.0
    occluded_s: float = 10.0
    lift_m: float = 0.10
    lift_s: float = 1.0
    carry_m: float = 0.15
    carry_s: float = 2.0
    reorient_deg: float = 45.0
    reorient_s: float = 1.5
    shake_m: float = 0.015
    shake_hz: float = 3.0
    shake_s: float = 2.0
    load_fraction: float = 0.5
    load_start_s: float = 9.5
    workers: int = 0

    def __post_init__(self) -> None:
        for split, n in self.clutter_trials:
            _check(n >= 1, f"hand_vla_eval.clutter_trials.{split}", "must be >= 1", n)
        lo, hi = self.clutter_objects
        _check(2 <= lo <= hi <= 8, "hand_vla_eval.clutter_objects", "must be [low, high] within the clutter scene's 2..8", self.clutter_objects)
        _check(self.occlusion_trials >= 1, "hand_vla_eval.occlusion_trials", "must be >= 1", self.occlusion_trials)
        _check(self.visible_s > 0 and self.occluded_s > 0, "hand_vla_eval.visible_s/occluded_s", "must be > 0", (self.visible_s, self.occluded_s))
        motion = self.visible_s + self.lift_s + self.carry_s + self.reorient_s + self.shake_s
        _check(motion <= self.load_start_s < self.visible_s + self.occluded_s, "hand_vla_eval.load_start_s",
               f"must fall after the motions ({motion:g} s) and before the end ({self.visible_s + self.occluded_s:g} s)", self.load_start_s)  # fmt: skip
        _check(0.0 <= self.load_fraction <= 2.0, "hand_vla_eval.load_fraction", "must be in [0, 2]", self.load_fraction)

    @property
    def clutter_splits(self) -> dict[str, int]:
        return dict(self.clutter_trials)


@dataclass(frozen=True)
class CrosssimEvalConfig:
    """The `crosssim_eval` stage (docs/crosssim.md): hand policies in MuJoCo and in its PyBullet twin on
    the first `clutter_trials` trials per split of hand_vla_eval's clutter plan (the same seeded scenes,
    operators and seeds). `policies`: names of hand_vla_eval's contenders (vla_<variant>, lstm,
    force_adaptive); one that reads the wrist camera also runs on Bullet's physics with MuJoCo's renderer.
    `bootstrap`: resamples of the objects for the transfer ratio's interval. `mujoco_rerun`: MuJoCo runs
    per policy made here (its first trials); the others are hand_vla_eval's rows of the same trials
    (the same trial code), which the re-run ones must reproduce exactly (at least 1; the trial count
    re-runs every one)."""

    clutter_trials: tuple[tuple[str, int], ...] = (("hand_train", 60), ("unseen", 30))
    policies: tuple[str, ...] = ("force_adaptive", "lstm", "vla_none", "vla_force", "vla_force_spatial")
    bootstrap: int = 2000
    mujoco_rerun: int = 3
    workers: int = 0

    def __post_init__(self) -> None:
        for split, n in self.clutter_trials:
            _check(n >= 1, f"crosssim_eval.clutter_trials.{split}", "must be >= 1", n)
        _check(len(self.policies) >= 1 and len(set(self.policies)) == len(self.policies), "crosssim_eval.policies",
               "must name at least one policy, each once", self.policies)  # fmt: skip
        _check(self.bootstrap >= 1, "crosssim_eval.bootstrap", "must be >= 1", self.bootstrap)
        _check(self.mujoco_rerun >= 1, "crosssim_eval.mujoco_rerun", "must be >= 1 (the check that hand_vla_eval's rows reproduce)", self.mujoco_rerun)


@dataclass(frozen=True)
class TeleopConfig:
    """The teleop stack (pipeline/teleop): mapping limits and the live pose endpoint. The input rate
    is the paper's 90 Hz (`pipeline.teleop.messages.VR_RATE_HZ`), recording the sim's 30 Hz."""

    workspace_lo: tuple[float, float, float] = (-0.20, -0.30, 0.02)  # m, world box the hand target stays in
    workspace_hi: tuple[float, float, float] = (0.30, 0.30, 0.45)
    max_speed_m_s: float = 0.5  # end-effector translation speed limit
    max_angular_speed_rad_s: float = 2.0
    stale_s: float = 0.1  # watchdog: a live stream older than this holds the arm
    port: int = 9870  # UDP port of the live endpoint (localhost)

    def __post_init__(self) -> None:
        _check(all(lo < hi for lo, hi in zip(self.workspace_lo, self.workspace_hi)), "teleop.workspace_lo/hi", "must have lo < hi per axis", (self.workspace_lo, self.workspace_hi))
        _check(self.max_speed_m_s > 0 and self.max_angular_speed_rad_s > 0, "teleop.max_speed_m_s/max_angular_speed_rad_s", "must be > 0", (self.max_speed_m_s, self.max_angular_speed_rad_s))
        _check(self.stale_s > 0, "teleop.stale_s", "must be > 0", self.stale_s)
        _check(0 <= self.port < 65536, "teleop.port", "must be a UDP port (0..65535)", self.port)


@dataclass(frozen=True)
class TeleopDemoConfig:
    """The `teleop_demo` stage: the simulated VR operator picks and places every object of `split`
    `repeats` times per variant (shared autonomy with the force-adaptive copilot; full teleoperation).

    Operator ranges are [low, high], sampled per session from the project seed. The copilot's
    force-adaptive parameters and the full-teleop hand operator are drawn from the `hand_demos`
    controller and teleop ranges: the same populations as the hand demonstrations.
    """

    split: str = "arm_train"
    max_objects: int = 0  # 0 = every object of the split (the smoke profile takes a few)
    repeats: int = 3  # sessions per object and variant
    variants: tuple[str, ...] = ("shared", "full")
    max_time_s: float = 30.0  # a session that runs longer is cut and counts as a failure
    render: bool = True  # record the three cameras (MCAP and dataset)
    workers: int = 0  # 0 = one per core
    session_hours: float = 1.0  # length of the modelled collection session (trajectories/hour/person)
    operator_reaction_delay_s: Range = (0.2, 0.45)
    operator_mean_speed_m_s: Range = (0.12, 0.25)
    operator_overshoot: Range = (0.0, 0.1)
    operator_position_error_m: Range = (-0.008, 0.008)
    operator_misjudge_prob: float = 0.15  # chance of a large misjudgement of the first pre-grasp
    operator_misjudge_m: Range = (0.02, 0.04)
    operator_tremor_m: Range = (0.0005, 0.002)
    operator_tremor_hz: Range = (6.0, 11.0)
    log_epoch: str = "2025-11-01T00:00:00Z"  # ISO 8601 UTC instant of session time 0 in the MCAP logs (same bytes every run)

    def __post_init__(self) -> None:
        try:
            utc = datetime.fromisoformat(self.log_epoch).utcoffset() == timedelta(0)
        except (TypeError, ValueError):
            utc = False
        _check(utc, "teleop_demo.log_epoch", "must be an ISO 8601 UTC time such as 2025-11-01T00:00:00Z", self.log_epoch)
        _check(self.repeats >= 1, "teleop_demo.repeats", "must be >= 1", self.repeats)
        _check(set(self.variants) <= {"shared", "full"} and len(self.variants) >= 1, "teleop_demo.variants", "must list shared and/or full", self.variants)
        _check(0 <= self.operator_misjudge_prob <= 1, "teleop_demo.operator_misjudge_prob", "must be in [0, 1]", self.operator_misjudge_prob)
        _check(self.session_hours > 0, "teleop_demo.session_hours", "must be > 0", self.session_hours)
        _check_ranges(self, "teleop_demo", "operator")

    def operator_ranges(self) -> dict[str, Any]:
        """The simulated VR operator's ranges (pipeline.teleop.vr_operator.sample_params) without the prefix."""
        return _group(self, "operator")


@dataclass(frozen=True)
class SADemosConfig:
    """The `sa_demos` collection: the simulated VR operator drives the arm over every object of `split`
    while DexGrasp-VLA drives the hand (shared autonomy), and the same operator does full teleoperation
    (its own hand tracking drives the fingers), until each object has `successes_per_object` successful
    sessions per variant or has used `max_attempts_per_object` (pipeline/rollout/attempts.py).

    copilot: `lerobot` (the hand_vla variant `copilot_variant`, deciding its grasps from the wrist
    camera and touch) or `force_adaptive` (the controller on the privileged proximity trigger). The
    operator's ranges and the log epoch are teleop_demo's `operator_*` and `log_epoch`: the same people.
    noise_*: DART noise (pipeline/teleop/noise.py), per attempt uniform in [low, high] (standard deviation
    of a smooth offset of the executed arm target; the recorded target is the operator's). Attempts
    alternate the target region's side per object (balance_sides) and grasp round objects with the
    fingers along the reach (round_grasp_along_reach: their yaw is invisible). replay_gate: the share of
    kept shared-autonomy sessions whose recorded actions, replayed open loop, must place the object
    again (in joint_abs and in `pi_uni.action_space`) for a policy result to be reported from them.
    """

    split: str = "arm_train"
    max_objects: int = 0  # 0 = every object of the split
    successes_per_object: int = 5  # the paper's 100 demonstrations over 20 objects
    max_attempts_per_object: int = 12
    variants: tuple[str, ...] = ("shared", "full")
    copilot: Literal["lerobot", "force_adaptive"] = "lerobot"
    copilot_variant: str = "force_spatial"  # the DexGrasp-VLA (models/hand_vla/<variant>) the copilot runs
    max_time_s: float = 30.0
    noise_position_m: Range = (0.0, 0.01)
    noise_vertical_m: Range = (0.0, 0.003)
    noise_yaw_rad: Range = (0.0, 0.02)
    balance_sides: bool = True
    round_grasp_along_reach: bool = True
    replay_gate: float = 0.95
    workers: int = 0  # 0 = one per core
    session_hours: float = 1.0  # the modelled collection session (trajectories/hour/person)

    def __post_init__(self) -> None:
        _check(self.successes_per_object >= 1, "sa_demos.successes_per_object", "must be >= 1", self.successes_per_object)
        _check(self.max_attempts_per_object >= self.successes_per_object, "sa_demos.max_attempts_per_object",
               f"must be >= successes_per_object ({self.successes_per_object})", self.max_attempts_per_object)  # fmt: skip
        _check(set(self.variants) <= {"shared", "full"} and "shared" in self.variants, "sa_demos.variants", "must list shared (and full)", self.variants)
        _check(0 < self.replay_gate <= 1, "sa_demos.replay_gate", "must be in (0, 1]", self.replay_gate)
        _check(self.max_time_s > 0 and self.session_hours > 0, "sa_demos.max_time_s", "and session_hours must be > 0", (self.max_time_s, self.session_hours))
        _check_ranges(self, "sa_demos", "noise")
        for f in ("noise_position_m", "noise_vertical_m", "noise_yaw_rad"):
            _check(getattr(self, f)[0] >= 0, f"sa_demos.{f}", "must be >= 0", getattr(self, f))


@dataclass(frozen=True)
class OperatorTimeModel:
    """What the simulation does not measure: resets, re-attempts and fatigue. Assumptions, not calibrated on people;
    the reasons for each default are in docs/operator_model.md."""

    reset_s: float = 12.0  # a person puts the object(s) back and re-homes the arm between trajectories (~10-15 s)
    retry_overhead_s: float = 6.0  # after a failure: back the arm off, re-open the hand, nudge the object back
    max_attempts: int = 3  # attempts on one trajectory before the operator gives up on it and resets
    fatigue_per_hour_per_dof: float = 0.005  # execution slows by this fraction per session hour per commanded DoF

    def __post_init__(self) -> None:
        for key in ("reset_s", "retry_overhead_s", "fatigue_per_hour_per_dof"):
            value = getattr(self, key)
            if not (isinstance(value, numbers.Real) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"key 'operator_model.{key}': must be a finite number >= 0, got {value!r}")
        m = self.max_attempts
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1:
            raise ConfigError(f"key 'operator_model.max_attempts': must be an integer >= 1, got {self.max_attempts!r}")

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ParallelConfig:
    """Where the parallel stages run their episodes (pipeline/parallel, docs/scale_out.md).

    backend `local`: worker processes on this machine (starts in well under a second). `dask`: a
    Dask cluster: a `distributed.LocalCluster` on this machine when `address` is "", else the
    scheduler at `address` (`tcp://host:8786`) whose workers run `dask worker`. Each stage's own
    `workers` key sets how many local workers; a remote cluster has the workers it has.
    """

    backend: Literal["local", "dask"] = "local"
    address: str = ""

    def __post_init__(self) -> None:
        _check(self.address == "" or self.address.startswith(("tcp://", "tls://", "inproc://")), "parallel.address",
               'must be "" (a LocalCluster here) or a scheduler address like tcp://host:8786', self.address)  # fmt: skip


@dataclass(frozen=True)
class BenchConfig:
    """The benchmarks: simulation speed (ticks per block, blocks), scale-out (episodes, no-op tasks),
    session-log size (teleop_demo sessions recorded in every log format) and the policy benchmark's
    sizes (inference iterations, end-to-end training steps per run, alternating rounds)."""

    ticks: int = 600
    repeats: int = 5
    parallel_episodes: int = 64  # hand-demo episodes timed per backend and worker count
    parallel_tasks: int = 200  # no-op tasks for the per-task overhead
    parallel_rounds: int = 3  # bench_parallel: rounds of the alternating 1-worker / 2-worker / Dask runs (median ratios)
    session_logs: int = 6  # teleop_demo sessions (alternately shared / full) recorded in every format
    policy_iters: int = 200  # bench_policy: chunk inferences timed per path
    policy_e2e_steps: int = 8  # bench_policy: optimiser steps of each end-to-end training run
    policy_rounds: int = 3  # bench_policy: rounds of the alternating end-to-end runs (the median is reported)

    def __post_init__(self) -> None:
        counts = (self.ticks, self.repeats, self.parallel_episodes, self.parallel_tasks, self.parallel_rounds, self.session_logs,
                  self.policy_iters, self.policy_e2e_steps, self.policy_rounds)  # fmt: skip
        _check(min(counts) >= 1, "bench", "every count must be >= 1", counts)


@dataclass(frozen=True)
class Params:
    """All of params.yaml."""

    seed: int = 0
    sim: SimConfig = field(default_factory=SimConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    grasp_check: GraspCheckConfig = field(default_factory=GraspCheckConfig)
    hand_demos: HandDemosConfig = field(default_factory=HandDemosConfig)
    tactile_ae: TactileAEStageConfig = field(default_factory=TactileAEStageConfig)
    lstm_hand: LSTMHandStageConfig = field(default_factory=LSTMHandStageConfig)
    lstm_hand_eval: LSTMHandEvalConfig = field(default_factory=LSTMHandEvalConfig)
    hand_vla_demos: HandVLADemosConfig = field(default_factory=HandVLADemosConfig)
    base_data: BaseDataConfig = field(default_factory=BaseDataConfig)
    base_model: BaseModelConfig = field(default_factory=BaseModelConfig)
    hand_vla: HandVLAConfig = field(default_factory=HandVLAConfig)
    hand_vla_eval: HandVLAEvalConfig = field(default_factory=HandVLAEvalConfig)
    crosssim_eval: CrosssimEvalConfig = field(default_factory=CrosssimEvalConfig)
    pi_uni: PiUniConfig = field(default_factory=PiUniConfig)
    pi_uni_privileged: PiUniPrivilegedConfig = field(default_factory=PiUniPrivilegedConfig)
    pi_uni_eval: PiUniEvalConfig = field(default_factory=PiUniEvalConfig)
    teleop: TeleopConfig = field(default_factory=TeleopConfig)
    teleop_demo: TeleopDemoConfig = field(default_factory=TeleopDemoConfig)
    sa_demos: SADemosConfig = field(default_factory=SADemosConfig)
    operator_model: OperatorTimeModel = field(default_factory=OperatorTimeModel)
    parallel: ParallelConfig = field(default_factory=ParallelConfig)
    bench: BenchConfig = field(default_factory=BenchConfig)


def replace(cfg: T, **changes: Any) -> T:
    """A copy of a frozen config with some fields changed (validated again)."""
    return dataclasses.replace(cfg, **changes)  # type: ignore[type-var]

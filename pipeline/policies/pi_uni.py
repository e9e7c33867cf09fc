"""pi_uni, the end-to-end arm-hand VLA: its named variants and the DexVLA config each one trains with.

Every variant is DexVLA (pipeline/policies/dexvla) SFT from the base model on the SFT path (frozen
vision, cached image tokens, bf16 where the CPU has it), reading the three cameras, the instruction,
the arm and hand joints, and how far the arm's command leads its measured pose when its arm acts in
hand-target increments (`ee_delta`: it must know where it has sent the arm). The variants
differ only as VARIANTS says: `uni_origin` without, `uni_enhance` with the Arm-Hand Feature
Enhancement (L_main + lambda (L_hand + L_arm)). No tactile input: the paper's pi_uni has none (its
tactile variants are another experiment).
"""

from __future__ import annotations

from typing import Any

from pipeline.config import PiUniConfig
from pipeline.data.schema import OBS_EE_COMMAND_OFFSET
from pipeline.errors import UnknownNameError
from pipeline.policies.dexvla import DexVLAConfig

VARIANTS: dict[str, dict[str, Any]] = {
    "uni_origin": {"feature_enhancement": False},
    "uni_enhance": {"feature_enhancement": True},
}
EXTRA_STATE = {"ee_delta": [OBS_EE_COMMAND_OFFSET], "joint_delta": [], "joint_abs": []}  # per arm action space


def policy_config(cfg: PiUniConfig, variant: str, layout: dict[str, Any]) -> DexVLAConfig:
    """Variant `variant`'s DexVLA config on the base model's `layout` (its padded [arm | hand] dims)."""
    if variant not in VARIANTS:
        raise UnknownNameError("pi_uni variant", variant, sorted(VARIANTS))
    return DexVLAConfig(
        cameras=None, tactile="none", extra_state=list(EXTRA_STATE[cfg.action_space]), enhancement_lambda=cfg.enhancement_lambda,
        freeze_vision=cfg.freeze_vision, vision_keypoints=cfg.vision_keypoints, train_autocast="auto", optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps, dropout=cfg.dropout,
        device="cpu", **VARIANTS[variant], **layout,
    )  # fmt: skip

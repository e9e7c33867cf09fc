"""Policies and their training.

- `pipeline.policies.dexvla`: DexVLA, a compact pi0-style flow-matching VLA with tactile inputs and Arm-Hand
  Feature Enhancement, as a LeRobot policy (type `dexvla`). One class serves as the hand copilot
  DexGrasp-VLA and as the end-to-end arm-hand policy pi_uni; the paper's ablations are configs of it.
- `pipeline.policies.train.train`: the one training entry point (seeded, resumable, validated on held-out
  episodes, SFT from a base checkpoint), for DexVLA or any LeRobot policy config.

Names are imported lazily, so importing a sibling module does not pull in LeRobot.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .dexvla import DexVLAConfig, DexVLAPolicy, make_dexvla_pre_post_processors
    from .dexvla.finetune import InitReport, init_from_base
    from .train import TrainResult, train

_EXPORTS = {
    "DexVLAConfig": "pipeline.policies.dexvla",
    "DexVLAPolicy": "pipeline.policies.dexvla",
    "make_dexvla_pre_post_processors": "pipeline.policies.dexvla",
    "InitReport": "pipeline.policies.dexvla.finetune",
    "init_from_base": "pipeline.policies.dexvla.finetune",
    "TrainResult": "pipeline.policies.train",
    "train": "pipeline.policies.train",
}
__all__ = [
    "DexVLAConfig",
    "DexVLAPolicy",
    "InitReport",
    "TrainResult",
    "init_from_base",
    "make_dexvla_pre_post_processors",
    "train",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'pipeline.policies' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)

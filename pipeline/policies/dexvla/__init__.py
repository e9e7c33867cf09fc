"""DexVLA: a compact pi0-style flow-matching VLA with tactile inputs and Arm-Hand Feature Enhancement.

Importing this package registers the `dexvla` policy type with LeRobot, so `make_policy`,
`make_pre_post_processors`, `PreTrainedPolicy.from_pretrained` and `lerobot-train
--policy.type=dexvla --policy.discover_packages_path=pipeline.policies.dexvla` all find it.
"""

import pipeline.policies.tactile_features  # noqa: F401  (registers the tactile-latent processor step a checkpoint may carry)

from .configuration_dexvla import DexVLAConfig
from .features import ArmHandSplit, MissingFeatureError
from .language import InstructionTokenizer
from .modeling_dexvla import DexVLAModel, DexVLAPolicy
from .processor_dexvla import (
    BatchFeaturesProcessorStep,
    InstructionTokenizerProcessorStep,
    make_dexvla_pre_post_processors,
)

__all__ = [
    "ArmHandSplit",
    "BatchFeaturesProcessorStep",
    "DexVLAConfig",
    "DexVLAModel",
    "DexVLAPolicy",
    "InstructionTokenizer",
    "InstructionTokenizerProcessorStep",
    "MissingFeatureError",
    "make_dexvla_pre_post_processors",
]

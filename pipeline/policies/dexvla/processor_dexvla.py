"""DexVLA's pre/post-processors: LeRobot's normalise/unnormalise steps plus the shipped instruction tokenizer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import TransitionKey
from lerobot.processor import (
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStep,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)
from lerobot.utils.constants import OBS_LANGUAGE_ATTENTION_MASK, OBS_LANGUAGE_TOKENS, OBS_STATE

from .configuration_dexvla import DexVLAConfig
from .features import MissingFeatureError
from .language import InstructionTokenizer


@dataclass
@ProcessorStepRegistry.register(name="dexvla_instruction_tokenizer")
class InstructionTokenizerProcessorStep(ObservationProcessorStep):
    """Tokenise the `task` string(s) into `observation.language.tokens` / `.attention_mask`, (B, max_length).

    The vocabulary travels in the step's state (saved next to the checkpoint), so a saved policy tokenises
    the same way even if the shipped vocabulary file changes later.
    """

    max_length: int = 16
    task_key: str = "task"
    tokenizer: InstructionTokenizer = field(default_factory=InstructionTokenizer.shipped, repr=False)

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        complementary = self.transition.get(TransitionKey.COMPLEMENTARY_DATA) or {}
        task = complementary.get(self.task_key)
        if task is None:
            raise MissingFeatureError(
                f"DexVLA uses the instruction but the batch has no {self.task_key!r} string; pass "
                "`task` with the observation (LeRobot datasets carry it per frame) or set use_language=False"
            )
        texts = [task] if isinstance(task, str) else list(task)
        tokens, mask = self.tokenizer(texts, self.max_length)
        device = next((v.device for v in observation.values() if isinstance(v, torch.Tensor)), None)
        new = dict(observation)
        new[OBS_LANGUAGE_TOKENS] = tokens if device is None else tokens.to(device)
        new[OBS_LANGUAGE_ATTENTION_MASK] = mask if device is None else mask.to(device)
        return new

    def get_config(self) -> dict[str, Any]:
        return {"max_length": self.max_length, "task_key": self.task_key}

    def state_dict(self) -> dict[str, torch.Tensor]:
        data = self.tokenizer.vocab_text.encode("utf-8")
        return {"vocabulary_utf8": torch.frombuffer(bytearray(data), dtype=torch.uint8).clone()}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        text = bytes(state["vocabulary_utf8"].to(torch.uint8).tolist()).decode("utf-8")
        self.tokenizer = InstructionTokenizer.from_vocab_text(text)

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        obs = features[PipelineFeatureType.OBSERVATION]
        for key in (OBS_LANGUAGE_TOKENS, OBS_LANGUAGE_ATTENTION_MASK):
            obs.setdefault(key, PolicyFeature(type=FeatureType.LANGUAGE, shape=(self.max_length,)))
        return features


@dataclass
@ProcessorStepRegistry.register(name="dexvla_batch_features")
class BatchFeaturesProcessorStep(ObservationProcessorStep):
    """Add the batch dimension to unbatched features LeRobot's own step leaves alone: tactile force (5, 3) ->
    (1, 5, 3), an extra state vector (6,) -> (1, 6).

    LeRobot's AddBatchDimension step only knows `observation.state` and images; a single rollout frame's
    tactile arrays would otherwise be read as a batch of 5 fingertips.
    """

    feature_ranks: dict[str, int] = field(default_factory=dict)  # key -> rank of one unbatched sample

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        new = dict(observation)
        for key, rank in self.feature_ranks.items():
            value = new.get(key)
            if isinstance(value, torch.Tensor) and value.dim() == rank:
                new[key] = value.unsqueeze(0)
        return new

    def get_config(self) -> dict[str, Any]:
        return {"feature_ranks": dict(self.feature_ranks)}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def make_dexvla_pre_post_processors(
    config: DexVLAConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Pre: rename -> add batch dim (state, images, then tactile) -> tokenise instruction -> device -> normalise.
    Post: unnormalise actions -> cpu. The normaliser's stats are saved with the checkpoint.
    """
    steps = make_default_policy_processor_steps(config, dataset_stats, normalizer_device=config.device)
    ranks = {  # LeRobot batches observation.state itself; every other state feature is ours to batch
        k: len(ft.shape)
        for k, ft in config.input_features.items()
        if ft.type is FeatureType.STATE and (len(ft.shape) > 1 or k != OBS_STATE)
    }
    input_steps: list[ProcessorStep] = [
        steps.rename_observations,
        steps.add_batch_dim,
        BatchFeaturesProcessorStep(ranks),
    ]
    if config.use_language:
        input_steps.append(InstructionTokenizerProcessorStep(max_length=config.tokenizer_max_length))
    input_steps += [steps.to_device, steps.normalize]
    return make_policy_processor_pipelines(
        input_steps=input_steps, output_steps=[steps.unnormalize, steps.to_cpu]
    )

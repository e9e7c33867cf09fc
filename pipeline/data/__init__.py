"""Datasets: LeRobot feature schemas, the resumable episode staging store, the writer and validation.

Typical stage: `schema = hand_demos_schema_for(hand_spec("xhand"))`; workers `EpisodeStore(dir,
schema).put(EpisodeMeta(...), frames)` for every index not in `done_indices()`; then
`write_lerobot_dataset(store, out, repo_id, schema, card_info=...)` and
`validate_dataset(out, repo_id, schema)` (its summary goes into the stage's metrics).
"""

from pipeline.data.episodes import Episode, EpisodeMeta, EpisodeStore
from pipeline.data.lerobot_writer import code_version, write_lerobot_dataset
from pipeline.data.schema import (
    ARM_HAND,
    ARM_SOURCE,
    HAND_DEMOS,
    HAND_SOURCE,
    INTERVENTION,
    SCHEMA_VERSION,
    DatasetSchema,
    FeatureSpec,
    Source,
    arm_hand_schema,
    arm_hand_schema_for,
    camera_feature,
    hand_demos_schema,
    hand_demos_schema_for,
    joint_vector,
    source_feature,
    tactile_features,
)
from pipeline.data.validate import validate_dataset

__all__ = [
    "ARM_HAND",
    "ARM_SOURCE",
    "INTERVENTION",
    "arm_hand_schema",
    "arm_hand_schema_for",
    "HAND_DEMOS",
    "HAND_SOURCE",
    "SCHEMA_VERSION",
    "DatasetSchema",
    "Episode",
    "EpisodeMeta",
    "EpisodeStore",
    "FeatureSpec",
    "Source",
    "camera_feature",
    "code_version",
    "hand_demos_schema",
    "hand_demos_schema_for",
    "joint_vector",
    "source_feature",
    "tactile_features",
    "validate_dataset",
    "write_lerobot_dataset",
]

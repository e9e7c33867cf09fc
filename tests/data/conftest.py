"""Shared fixtures: the Xhand `hand_demos` schema, five staged episodes and their written dataset."""

from __future__ import annotations

from pathlib import Path

import pytest
from data_helpers import CARD, REPO_ID, stage

from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.recording import hand_demos_schema_for
from pipeline.data.schema import DatasetSchema
from pipeline.sim.hand import hand_spec


@pytest.fixture(scope="session")
def schema() -> DatasetSchema:
    return hand_demos_schema_for(hand_spec("xhand"))


@pytest.fixture(scope="session")
def staged(tmp_path_factory: pytest.TempPathFactory, schema: DatasetSchema) -> EpisodeStore:
    """Five staged episodes (indices 0, 1, 3, 4, 7; 20-40 frames; controller and teleop). Read only."""
    return stage(tmp_path_factory.mktemp("staged"), schema)


@pytest.fixture(scope="session")
def written(tmp_path_factory: pytest.TempPathFactory, staged: EpisodeStore, schema: DatasetSchema) -> Path:
    """The staged episodes written as a LeRobot dataset. Read only: copy it before tampering."""
    out = tmp_path_factory.mktemp("written") / "hand_demos"
    return write_lerobot_dataset(staged, out, REPO_ID, schema, card_info=CARD, progress=False)

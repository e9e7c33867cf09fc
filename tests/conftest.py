"""Shared fixtures: an in-memory object catalog and offline settings for every test."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")

import pytest  # noqa: E402

from pipeline.config import ObjectsConfig, SimConfig  # noqa: E402
from pipeline.sim.objects import Catalog, make_catalog  # noqa: E402


@pytest.fixture(scope="session")
def catalog() -> Catalog:
    return Catalog(make_catalog(ObjectsConfig(), seed=0))


@pytest.fixture(scope="session")
def sim() -> SimConfig:
    return SimConfig()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The DAG tests first (a stable sort): under the README's `pytest -n auto --dist loadfile`
    the smoke DAG then runs on one worker from the start while the others take every other file."""
    items.sort(key=lambda item: item.get_closest_marker("dag") is None)

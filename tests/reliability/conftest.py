"""Fault-injection helpers: a scratch project folder (params + catalog) and entry points run as a user would."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from faults import ROOT


@pytest.fixture
def project(tmp_path: Path, catalog) -> Path:
    """A folder with params.yaml and the object catalog, where stages and CLIs run."""
    from pipeline.paths import CATALOG
    from pipeline.sim.objects import save_catalog

    shutil.copy(ROOT / "params.yaml", tmp_path / "params.yaml")
    save_catalog(catalog.df, tmp_path / CATALOG)
    return tmp_path

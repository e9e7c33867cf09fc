"""The evaluation flow gives the stage's trial rows, whichever Prefect task runner runs them: in the
flow's process, or on a Dask LocalCluster through prefect-dask (the same cluster the stages' pool uses)."""

from __future__ import annotations

import json

import pytest

from pipeline import paths
from pipeline.config import ParallelConfig
from pipeline.errors import ConfigError
from pipeline.eval.hand_vla import _trial
from pipeline.flows import evaluate as flow_module
from pipeline.flows.runners import task_runner
from pipeline.params import load_params
from pipeline.sim.objects import save_catalog


@pytest.fixture(scope="module")
def catalog_file(tmp_path_factory, catalog):
    path = tmp_path_factory.mktemp("objects") / "catalog.parquet"
    save_catalog(catalog.df, path)
    return path


@pytest.fixture
def on_catalog(monkeypatch, catalog_file):
    monkeypatch.setattr(paths, "CATALOG", str(catalog_file))


def test_rows_match_the_stage_on_every_runner(tmp_path, on_catalog):
    params = load_params()
    trials = flow_module.plan(params, ["clutter"], limit=2)
    (contender,) = flow_module.select(params, ["force_adaptive"], {})
    direct = [_trial((params.sim, str(paths.CATALOG), params.hand_demos, params.hand_vla_eval, contender, t)) for t in trials]
    for name, cfg, workers in (("thread", ParallelConfig(), 1), ("dask", ParallelConfig(backend="dask"), 2)):
        out = tmp_path / name
        report = flow_module.evaluate_hand_policies.with_options(task_runner=task_runner(cfg, workers))(
            policies=["force_adaptive"], protocols=["clutter"], limit=2, out=str(out))  # fmt: skip
        assert report["trials"] == direct, name
        saved = json.loads((out / "report.json").read_text())
        assert saved["clutter"]["success"]["force_adaptive"]["trials"] == 2
        assert (out / "success.png").stat().st_size > 0


def test_bad_names_are_rejected_with_what_is_known(tmp_path, on_catalog):
    params = load_params()
    with pytest.raises(ConfigError, match="known: .*force_adaptive"):
        flow_module.select(params, ["vla_forse"], {})
    with pytest.raises(ConfigError, match="no LeRobot pretrained_model"):
        flow_module.select(params, [], {"mine": str(tmp_path)})
    with pytest.raises(ConfigError, match="known protocols"):
        flow_module.plan(params, ["blackout"], 1)


def test_the_local_backend_uses_a_process_pool_that_dies_with_the_flow():
    from prefect.task_runners import ProcessPoolTaskRunner, ThreadPoolTaskRunner

    assert isinstance(task_runner(ParallelConfig(), 1), ThreadPoolTaskRunner)
    pool = task_runner(ParallelConfig(), 2, threads=1)
    assert isinstance(pool, ProcessPoolTaskRunner)
    assert pool._initializer.__name__ == "_init_worker"  # PR_SET_PDEATHSIG + the parent watchdog

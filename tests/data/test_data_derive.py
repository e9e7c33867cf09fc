"""Derived datasets: the source's columns unchanged, the new feature with its stats, validated, written atomically."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from data_helpers import REPO_ID
from lerobot.datasets.compute_stats import compute_episode_stats
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from pipeline.data.derive import derive_dataset, read_schema
from pipeline.data.schema import OBS_TACTILE_FORCE, SCHEMA_VERSION, FeatureSpec
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths

NORM = FeatureSpec("observation.tactile.force_norm", "float32", (5,), None, "N", "resultant force magnitude per fingertip")


def _norm(cols):
    return {NORM.key: np.linalg.norm(cols[OBS_TACTILE_FORCE], axis=-1).astype(np.float32)}


def _derive(written, tmp_path, compute=_norm, batch_frames=7, name="derived"):
    src = DatasetPaths(str(written), REPO_ID, "")
    out = DatasetPaths(str(tmp_path / name), f"dexcopilot/{name}", "")
    card = {"description": "force magnitudes", "params": {"what": "test"}}
    return derive_dataset(src, out, name, [NORM], [OBS_TACTILE_FORCE], compute, card, progress=False, batch_frames=batch_frames), out


def test_a_derived_dataset_keeps_every_source_value_and_adds_the_feature_with_its_stats(written, schema, tmp_path):
    summary, out = _derive(written, tmp_path)
    ds = LeRobotDataset(out.repo_id, root=out.root, video_backend="pyav")
    src = LeRobotDataset(REPO_ID, root=written, video_backend="pyav")
    assert summary["frames"] == src.num_frames and summary["episodes"] == src.num_episodes
    # every source column, bit for bit; the new one equals the function of its inputs
    a, b = pq.read_table(written / "data/chunk-000/file-000.parquet"), pq.read_table(f"{out.root}/data/chunk-000/file-000.parquet")
    assert all(a.column(c).equals(b.column(c)) for c in a.column_names)
    table = ds.hf_dataset.with_format("numpy")[:]
    np.testing.assert_array_equal(table[NORM.key], _norm({OBS_TACTILE_FORCE: table[OBS_TACTILE_FORCE]})[NORM.key])
    # the schema: the new feature after the last observation, in info.json, stats.json and every episode's stats
    derived = read_schema(out.root)
    assert derived.id == f"derived v{SCHEMA_VERSION}" and derived.keys == (*schema.keys[:5], NORM.key, *schema.keys[5:])
    assert list(ds.meta.features)[: len(derived.keys)] == list(derived.keys)
    episodes = pq.read_table(f"{out.root}/meta/episodes/chunk-000/file-000.parquet").to_pylist()
    for ep in episodes:
        rows = table[NORM.key][ep["dataset_from_index"] : ep["dataset_to_index"]]
        want = compute_episode_stats({NORM.key: rows}, {NORM.key: NORM.lerobot()})[NORM.key]
        for stat, value in want.items():
            np.testing.assert_allclose(ep[f"stats/{NORM.key}/{stat}"], value, rtol=1e-6, err_msg=stat)
    np.testing.assert_allclose(ds.meta.stats[NORM.key]["max"], table[NORM.key].max(axis=0), rtol=1e-6)
    np.testing.assert_allclose(ds.meta.stats[NORM.key]["mean"], table[NORM.key].mean(axis=0), rtol=1e-5)
    assert ds.meta.stats[OBS_TACTILE_FORCE] is not None
    # the card and metadata say where it came from; per-episode rows are the source's
    meta = json.loads(Path(out.root, "meta/dexcopilot.json").read_text())
    assert meta["card_info"]["derived_from"]["repo_id"] == REPO_ID and len(meta["card_info"]["derived_from"]["sha256"]) == 64
    assert (written / "meta/dexcopilot_episodes.jsonl").read_text() == Path(out.root, "meta/dexcopilot_episodes.jsonl").read_text()
    card = Path(out.root, "README.md").read_text()
    assert REPO_ID in card and meta["card_info"]["derived_from"]["sha256"] in card and NORM.key in card


def test_the_result_does_not_depend_on_the_batching(written, tmp_path):
    _derive(written, tmp_path, batch_frames=7, name="a")
    _derive(written, tmp_path, batch_frames=4096, name="b")
    for rel in ("data/chunk-000/file-000.parquet", "meta/stats.json"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel


def test_bad_inputs_are_errors_naming_the_feature(written, tmp_path):
    src = DatasetPaths(str(written), REPO_ID, "")
    out = DatasetPaths(str(tmp_path / "x"), "dexcopilot/x", "")
    with pytest.raises(DatasetError, match="observation.images.wrist.*not in its schema"):
        derive_dataset(src, out, "x", [NORM], ["observation.images.wrist"], _norm, {}, progress=False)
    with pytest.raises(DatasetError, match="already has features \\['observation.tactile.force'\\]"):
        derive_dataset(src, out, "x", [FeatureSpec(OBS_TACTILE_FORCE, "float32", (5, 3), None, "N", "")], [OBS_TACTILE_FORCE], _norm, {}, progress=False)
    with pytest.raises(DatasetError, match="no dataset here"):
        derive_dataset(DatasetPaths(str(tmp_path / "none"), "x/none", ""), out, "x", [NORM], [OBS_TACTILE_FORCE], _norm, {}, progress=False)
    assert not (tmp_path / "x").exists()


def test_a_failure_keeps_the_previous_output_and_leaves_no_partial_folder(written, tmp_path):
    _, out = _derive(written, tmp_path)
    before = (tmp_path / "derived/data/chunk-000/file-000.parquet").read_bytes()

    def nan(cols):
        got = _norm(cols)
        got[NORM.key][0, 0] = np.nan
        return got

    with pytest.raises(DatasetError, match="force_norm' has NaN/Inf at frames \\[0\\]"):
        _derive(written, tmp_path, compute=nan)
    assert (tmp_path / "derived/data/chunk-000/file-000.parquet").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["derived"]
    shutil.rmtree(out.root)

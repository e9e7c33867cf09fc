"""Validation: a good dataset gives its summary; each kind of damage is named by episode and feature."""

import json
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from data_helpers import EPISODES, REPO_ID, episode_meta, stage, synthetic_frames

from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.schema import SCHEMA_VERSION, DatasetSchema, Source, hand_demos_schema
from pipeline.data.validate import validate_dataset
from pipeline.errors import DatasetError
from pipeline.sim.hand import hand_spec

DATA = "data/chunk-000/file-000.parquet"


def test_a_good_dataset_passes_with_its_summary(written, schema):
    s = validate_dataset(written, REPO_ID, schema, fps=30)
    assert s["episodes"] == 5 and s["frames"] == sum(n for _, _, n in EPISODES)
    assert s["per_source"]["controller"]["episodes"] == 3 and s["per_source"]["teleop"]["successes"] == 1
    assert s["frames_per_source"]["provenance.hand_source"] == {"controller": 77, "teleop": 71}
    assert (s["schema"], s["schema_version"]) == ("hand_demos", SCHEMA_VERSION)


def test_nan_is_named_by_episode_feature_and_frame(tmp_path, schema, monkeypatch):
    import pipeline.data.schema as schema_module

    store = EpisodeStore(tmp_path / "store", schema)
    bad = synthetic_frames(schema, 20, Source.CONTROLLER, seed=2)
    bad["observation.tactile.force"][7, 1, 2] = np.nan
    with pytest.raises(schema_module.FrameValueError, match="episode 2: feature 'observation.tactile.force' has NaN/Inf at frames \\[7\\]"):
        store.put(episode_meta(2, "controller"), bad)  # the stager refuses it
    monkeypatch.setattr(schema_module, "_check_values", lambda *a: None)  # as code without that check would have
    for i in range(3):
        store.put(episode_meta(i, "controller"), bad if i == 2 else synthetic_frames(schema, 20, Source.CONTROLLER, seed=i))
    out = write_lerobot_dataset(store, tmp_path / "out", REPO_ID, schema, progress=False)
    with pytest.raises(
        DatasetError, match="episode 2: feature 'observation.tactile.force' has NaN/Inf at frames \\[7\\]"
    ):
        validate_dataset(out, REPO_ID, schema)


def test_a_wrong_shape_is_named(written, schema):
    other_grid = hand_demos_schema(
        [a.joint for a in hand_spec("xhand").actuators], hand_spec("xhand").finger_names, (8, 12)
    )
    with pytest.raises(
        DatasetError, match="feature 'observation.tactile.raw' has shape \\(5, 10, 12, 3\\).*expects \\(5, 8, 12, 3\\)"
    ):
        validate_dataset(written, REPO_ID, other_grid)


def test_a_missing_feature_is_named(tmp_path, schema):
    without_slip = DatasetSchema(
        schema.name, schema.version, tuple(f for f in schema.features if f.key != "observation.tactile.slip")
    )
    out = write_lerobot_dataset(
        stage(tmp_path / "store", without_slip, EPISODES[:2]), tmp_path / "out", REPO_ID, without_slip, progress=False
    )
    with pytest.raises(DatasetError, match=f"{out}: feature 'observation.tactile.slip' is missing"):
        validate_dataset(out, REPO_ID, schema)


def test_a_bad_timestamp_is_named(tmp_path, written, schema):
    broken = shutil.copytree(written, tmp_path / "broken")
    pf = pq.ParquetFile(broken / DATA)
    table = pf.read()
    ts = table.column("timestamp").to_numpy().copy()
    ep1 = int(np.flatnonzero(table.column("episode_index").to_numpy() == 1)[0])
    ts[ep1 + 5] += 0.01  # a dropped/late frame in episode 1
    table = table.set_column(table.schema.get_field_index("timestamp"), "timestamp", pa.array(ts, pa.float32()))
    pq.write_table(table, broken / DATA)
    with pytest.raises(
        DatasetError, match="episode 1: feature 'timestamp' is 0.176667 s at frame 5, expected 0.166667 s"
    ):
        validate_dataset(broken, REPO_ID, schema)


def test_missing_episode_metadata_and_other_schema_versions_fail(tmp_path, written, schema):
    broken = shutil.copytree(written, tmp_path / "broken")
    path = broken / "meta/dexcopilot_episodes.jsonl"
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:-1]))
    with pytest.raises(DatasetError, match="dexcopilot_episodes.jsonl: 4 episode rows for 5 episodes"):
        validate_dataset(broken, REPO_ID, schema)

    meta = json.loads((broken / "meta/dexcopilot.json").read_text())
    meta["schema"]["version"] = 0
    (broken / "meta/dexcopilot.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=f"written with schema hand_demos v0, expected hand_demos v{SCHEMA_VERSION}"):
        validate_dataset(broken, REPO_ID, schema)


def test_a_missing_dataset_is_an_error_and_is_not_created(tmp_path, schema):
    with pytest.raises(DatasetError, match="not a LeRobot dataset"):
        validate_dataset(tmp_path / "nothing", REPO_ID, schema)
    assert not (tmp_path / "nothing").exists()

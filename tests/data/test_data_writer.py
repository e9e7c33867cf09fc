"""Staged episodes -> LeRobot v3 dataset: exact values, order, metadata, card, determinism, clean overwrite."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from data_helpers import CARD, EPISODES, REPO_ID, episode_meta, stage, synthetic_frames
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.schema import SCHEMA_VERSION, Source
from pipeline.errors import DatasetError

REPO_ROOT = Path(__file__).resolve().parents[2]
ORDER = sorted(index for index, _, _ in EPISODES)  # dataset episode i = i-th smallest staged index


def _load(root):
    return LeRobotDataset(REPO_ID, root=root, video_backend="pyav")


def test_lerobot_loads_every_value_exactly_in_index_order(written, staged, schema):
    ds = _load(written)
    assert ds.meta.info.codebase_version.startswith("v3") and ds.fps == 30
    assert ds.num_episodes == len(EPISODES)
    assert ds.num_frames == sum(n for _, _, n in EPISODES)
    table = ds.hf_dataset.with_format("numpy")
    for position, index in enumerate(ORDER):
        ep = ds.meta.episodes[position]
        rows = table[ep["dataset_from_index"] : ep["dataset_to_index"]]
        source = staged.load(index)
        for key in schema.keys:
            np.testing.assert_array_equal(rows[key].reshape(source.frames[key].shape), source.frames[key], err_msg=key)
        n = source.n_frames
        np.testing.assert_array_equal(rows["frame_index"], np.arange(n))
        np.testing.assert_allclose(rows["timestamp"], np.arange(n) / 30, atol=1e-6)
        assert ep["tasks"] == [source.meta.task]
    # And through LeRobot's own item access (torch tensors, the task string per frame).
    first_teleop = ds.meta.episodes[ORDER.index(3)]["dataset_from_index"] + 2
    item = ds[first_teleop]
    assert item["task"] == "pick up the blue bottle" and int(item["provenance.hand_source"]) == Source.TELEOP
    np.testing.assert_array_equal(
        item["observation.tactile.raw"].numpy(), staged.load(3).frames["observation.tactile.raw"][2]
    )


def test_stats_metadata_and_card(written, schema):
    ds = _load(written)
    assert set(schema.keys) <= set(ds.meta.stats)
    np.testing.assert_allclose(ds.meta.stats["provenance.hand_source"]["max"], [Source.TELEOP])

    rows = [json.loads(line) for line in (written / "meta/dexcopilot_episodes.jsonl").read_text().splitlines()]
    assert [r["episode_index"] for r in rows] == list(range(len(EPISODES)))
    assert [r["staged_index"] for r in rows] == ORDER
    for r in rows:
        expected = episode_meta(r["staged_index"], r["source"]).to_json()
        assert {k: r[k] for k in expected if k != "index"} == {k: v for k, v in expected.items() if k != "index"}

    meta = json.loads((written / "meta/dexcopilot.json").read_text())
    assert meta["schema"]["name"] == "hand_demos" and meta["schema"]["features"]["observation.effort"]["unit"] == "N m"
    assert meta["per_source"]["controller"] == {"episodes": 3, "frames": 77, "successes": 2, "success_rate": 2 / 3}
    assert meta["per_source"]["teleop"]["episodes"] == 2

    card = (written / "README.md").read_text()
    assert "Synthetic hand demos for the data layer tests." in card
    assert "| controller | 3 | 77 | 2 | 66.7% |" in card and "| teleop | 2 | 71 | 1 | 50.0% |" in card
    assert f"`hand_demos` version {SCHEMA_VERSION}" in card and meta["code_version"] in card
    assert "simulated operator model" in card and '"n_teleop": 2' in card


_WRITE_IN_SUBPROCESS = """
import json, sys
from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.recording import hand_demos_schema_for
from pipeline.sim.hand import hand_spec
store, out, repo_id, card = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
schema = hand_demos_schema_for(hand_spec("xhand"))
write_lerobot_dataset(EpisodeStore(store), out, repo_id, schema, card_info=card, progress=False)
"""


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_staged_episodes_give_byte_identical_files(tmp_path, written, staged, schema):
    """Again in this process, and in another with another hash seed (set iteration order must not leak)."""
    again = write_lerobot_dataset(staged, tmp_path / "again", REPO_ID, schema, card_info=CARD, progress=False)
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    args = [str(staged.root), str(tmp_path / "other"), REPO_ID, json.dumps(CARD)]
    subprocess.run([sys.executable, "-c", _WRITE_IN_SUBPROCESS, *args], check=True, env=env, cwd=REPO_ROOT)
    expected = _files(written)
    assert "data/chunk-000/file-000.parquet" in expected and "meta/stats.json" in expected
    for out in (again, tmp_path / "other"):
        got = _files(out)
        assert sorted(got) == sorted(expected)
        assert [k for k in expected if got[k] != expected[k]] == []


def test_rewrite_replaces_the_previous_output_cleanly(tmp_path, schema):
    store = stage(tmp_path / "store", schema, EPISODES[:2])
    out = tmp_path / "out"
    write_lerobot_dataset(store, out, REPO_ID, schema, progress=False)
    (out / "stale.txt").write_text("from an older run")
    store.put(episode_meta(9, "teleop"), synthetic_frames(schema, 21, Source.TELEOP, seed=9))
    write_lerobot_dataset(store, out, REPO_ID, schema, progress=False)
    assert not (out / "stale.txt").exists()
    assert _load(out).num_episodes == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "store"]  # no partial folder left


def test_a_bad_staged_episode_fails_naming_it_and_keeps_the_old_output(tmp_path, schema):
    out = tmp_path / "out"
    write_lerobot_dataset(stage(tmp_path / "good", schema, EPISODES[:1]), out, REPO_ID, schema, progress=False)
    store = EpisodeStore(tmp_path / "bad")  # no schema: the bad arrays get staged
    frames = synthetic_frames(schema, 20, Source.TELEOP, seed=0)
    store.put(episode_meta(0, "teleop"), frames)
    store.put(episode_meta(1, "teleop"), {**frames, "observation.state": frames["observation.state"][:, :11]})
    with pytest.raises(
        DatasetError, match="staged episode 1: feature 'observation.state' has per-frame shape \\(11,\\)"
    ):
        write_lerobot_dataset(store, out, REPO_ID, schema, progress=False)
    assert _load(out).num_episodes == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad", "good", "out"]


def test_an_empty_store_is_an_error(tmp_path, schema):
    with pytest.raises(DatasetError, match="no finished episodes"):
        write_lerobot_dataset(EpisodeStore(tmp_path / "empty"), tmp_path / "out", REPO_ID, schema)

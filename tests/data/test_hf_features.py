"""`linear_features()` builds the same `datasets.Features` as upstream's quadratic constructor."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from data_helpers import REPO_ID
from datasets.features import features as hf
from datasets.features.features import Features, Image, List, Value, Video

from pipeline.data.hf_features import linear_features, linear_init


def _same(a: Features, b: Features) -> None:
    assert type(a) is type(b) is Features
    assert list(a) == list(b) and dict(a) == dict(b)
    assert [type(v) for v in a.values()] == [type(v) for v in b.values()]
    assert repr(a) == repr(b)
    assert a._column_requires_decoding == b._column_requires_decoding


def _both(build) -> tuple[Features, Features]:
    upstream = build()
    with linear_features():
        ours = build()
    return upstream, ours


def test_every_parquet_schema_of_a_written_dataset_gives_the_same_features(written: Path):
    files = sorted(written.rglob("*.parquet"))
    assert any("episodes" in str(f) for f in files) and any("data" in str(f) for f in files)
    widest = 0
    for f in files:
        schema = pq.read_schema(f)
        widest = max(widest, len(schema))
        _same(*_both(lambda: Features.from_arrow_schema(schema)))
    assert widest > 100  # the episodes table, with a statistics column per feature and statistic


def test_old_style_lists_nested_dicts_and_decodable_features_are_converted_alike():
    spec = {
        "a": [Value("int32")],
        "b": {"c": [[Value("float32")]], "d": Value("string")},
        "img": Image(),
        "imgs": [Image(decode=False)],
        "clip": Video(decode=False),
        "deep": {"x": {"y": [{"z": Image()}]}},
    }
    upstream, ours = _both(lambda: Features(spec))
    _same(upstream, ours)
    assert isinstance(ours["a"], List) and isinstance(ours["b"]["c"].feature, List)  # [f] -> List(f), nested too
    assert ours._column_requires_decoding == {"a": False, "b": False, "img": True, "imgs": False, "clip": False, "deep": True}


def test_keyword_and_copied_features_match_and_stay_in_sync_after_edits():
    upstream, ours = _both(lambda: Features(x=Value("int64"), img=Image()))
    _same(upstream, ours)
    _same(*_both(lambda: copy.deepcopy(upstream)))  # deepcopy rebuilds through __reduce__ -> Features(...)
    ours["y"] = Image()  # later edits still go through upstream's synced __setitem__
    assert ours._column_requires_decoding["y"] is True


def test_a_lerobot_metadata_open_reads_the_same_episode_table(written: Path):
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    upstream, ours = _both(lambda: LeRobotDatasetMetadata(REPO_ID, root=written))
    _same(upstream.episodes.features, ours.episodes.features)
    assert upstream.episodes.to_pandas().equals(ours.episodes.to_pandas())
    assert upstream.stats.keys() == ours.stats.keys()


def test_the_block_restores_upstream_on_exit_and_on_error_and_nests():
    original = hf.Features.__init__
    with linear_features():
        assert hf.Features.__init__ is linear_init
        with linear_features():
            assert hf.Features.__init__ is linear_init
        assert hf.Features.__init__ is linear_init
    assert hf.Features.__init__ is original
    with pytest.raises(RuntimeError), linear_features():
        raise RuntimeError("boom")
    assert hf.Features.__init__ is original


def test_as_a_decorator_it_applies_per_call():
    @linear_features()
    def inside() -> object:
        return hf.Features.__init__

    assert inside() is linear_init and inside() is linear_init
    assert hf.Features.__init__ is not linear_init


def test_the_open_benchmark_reports_both_ways_on_the_same_table(written: Path, tmp_path: Path):
    from benchmarks.dataset_open import main

    out = tmp_path / "open.json"
    report = main(["--root", str(written), "--repeats", "1", "--out", str(out)])
    (row,) = report["datasets"]
    assert row["same_table"] and row["file_columns"] > 100 and row["episodes"] == 5
    assert set(row["median_s"]) == {"upstream", "linear"} and row["speedup"] > 0
    assert json.loads(out.read_text())["datasets"][0]["dataset"] == str(written)


def test_the_open_benchmark_names_a_folder_without_a_dataset(tmp_path: Path):
    from benchmarks.dataset_open import main
    from pipeline.errors import DatasetError

    with pytest.raises(DatasetError, match="no LeRobot dataset here"):
        main(["--root", str(tmp_path), "--out", str(tmp_path / "x.json")])

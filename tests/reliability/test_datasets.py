"""Items 3 and 6: no bad sample reaches a dataset, a failed publish keeps the old dataset, a damaged
staged episode is reported by name and collected again."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import hand_demos_schema_for
from pipeline.data.schema import FrameValueError, Source
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths
from pipeline.rollout.collect import collect
from pipeline.sim.hand import hand_spec

SCHEMA = hand_demos_schema_for(hand_spec("xhand"))


@dataclass(frozen=True)
class Spec:
    index: int


def frames(n: int = 12, seed: int = 0) -> dict[str, np.ndarray]:
    gen = np.random.default_rng(seed)
    out = {f.key: gen.normal(size=(n, *f.shape)).astype(np.float32) for f in SCHEMA.features if f.dtype == "float32"}
    out["provenance.hand_source"] = np.full((n, 1), int(Source.CONTROLLER), np.int64)
    return out


def meta(index: int, **kw) -> EpisodeMeta:
    return EpisodeMeta(index=index, source="controller", task="grasp the red mug", object_name="red mug", seed=index, success=True, **kw)


BAD: set[int] = set()


def worker(spec: Spec) -> tuple[EpisodeMeta, dict]:
    f = frames(seed=spec.index)
    if spec.index in BAD:
        f["action"][3, 2] = np.nan
    if spec.index == 99:
        return meta(spec.index, health={"unstable": True, "reason": "sim_unstable: bad_qacc x1"}), f
    return meta(spec.index), f


def test_a_nan_episode_is_rejected_and_tried_again(tmp_path):
    store = EpisodeStore(tmp_path, SCHEMA)
    BAD.add(1)
    first = collect(store, [Spec(0), Spec(1), Spec(99)], worker, workers=1, desc="faulty")
    assert first["rejected"] == 2 and store.done_indices() == [0]
    reasons = {i: (r["kind"], r["reason"]) for i, r in store.rejected().items()}
    assert reasons[1][0] == "invalid_frame" and "feature 'action' has NaN/Inf at frames [3]" in reasons[1][1]
    assert reasons[99] == ("sim_unstable", "sim_unstable: bad_qacc x1")
    with pytest.raises(FrameValueError, match="action"):
        store.put(meta(5), {**frames(), "action": np.full((12, 12), np.inf, np.float32)})
    BAD.clear()
    again = collect(store, [Spec(0), Spec(1)], worker, workers=1, desc="fixed")  # never reused: collected again
    assert again == {"planned": 2, "reused": 1, "collected": 1, "rejected": 0, "repaired": 0}
    assert store.done_indices() == [0, 1] and store.rejected() == {}


def test_a_failing_publish_keeps_the_previous_dataset(tmp_path):
    where = DatasetPaths(str(tmp_path / "ds"), "test/ds", str(tmp_path / "staging"))
    store = EpisodeStore(where.staging, SCHEMA)
    store.put(meta(0), frames())
    publish_dataset(store, where, SCHEMA, 30, {"description": "good"}, progress=False)
    before = sorted(p.relative_to(tmp_path) for p in (tmp_path / "ds").rglob("*"))
    np.savez_compressed(store.root / "episode_000000.npz", **{**frames(), "action": np.full((12, 12), np.nan, np.float32)})
    with pytest.raises(DatasetError, match="NaN"):  # staged by older code, bypassing the check in put
        publish_dataset(store, where, SCHEMA, 30, {"description": "bad"}, progress=False)
    assert sorted(p.relative_to(tmp_path) for p in (tmp_path / "ds").rglob("*")) == before
    assert not list(tmp_path.glob(".ds.partial*"))


def test_a_truncated_staged_episode_is_named_and_collected_again(tmp_path):
    store = EpisodeStore(tmp_path, SCHEMA)
    collect(store, [Spec(0), Spec(1)], worker, workers=1, desc="first")
    npz = tmp_path / "episode_000001.npz"
    npz.write_bytes(npz.read_bytes()[:200])  # a disk that filled up, a copy cut short
    with pytest.raises(DatasetError, match=r"episode_000001.npz: cannot read staged episode 1 .*delete it and collect it again"):
        store.load(1)
    again = collect(store, [Spec(0), Spec(1)], worker, workers=1, desc="resume")
    assert again["repaired"] == 1 and again["reused"] == 1 and store.load(1).n_frames == 12

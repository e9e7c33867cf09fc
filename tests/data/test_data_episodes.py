"""The staging store: exact round trip, resume after a crash, atomic writes, concurrent workers."""

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest
from data_helpers import episode_meta, synthetic_frames

from pipeline.data import episodes
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.recording import hand_demos_schema_for
from pipeline.data.schema import Source
from pipeline.errors import DatasetError
from pipeline.sim.hand import hand_spec


def test_round_trip_is_exact(tmp_path, schema):
    store = EpisodeStore(tmp_path, schema)
    frames = synthetic_frames(schema, 25, Source.CONTROLLER, seed=3)
    meta = episode_meta(5, "controller")
    store.put(meta, frames)
    ep = store.load(5)
    assert ep.meta == meta and ep.n_frames == 25 == store.n_frames(5)
    assert set(ep.frames) == set(frames)
    for key, value in frames.items():
        assert ep.frames[key].dtype == value.dtype
        np.testing.assert_array_equal(ep.frames[key], value)
    assert [e.meta.index for e in store] == [5]


def test_resume_sees_finished_episodes_and_ignores_crash_leftovers(tmp_path, schema):
    store = EpisodeStore(tmp_path, schema)
    for i in (0, 2, 3):
        store.put(episode_meta(i, "teleop"), synthetic_frames(schema, 20, Source.TELEOP, seed=i))
    # What a crash leaves: a temp file mid-write, and arrays whose sidecar was never written.
    stray = tmp_path / ".episode_000001.npz.12345.tmp"
    stray.write_bytes(b"half an episode")
    orphan = tmp_path / "episode_000004.npz"
    orphan.write_bytes((tmp_path / "episode_000000.npz").read_bytes())
    lone_sidecar = tmp_path / "episode_000005.json"  # its arrays were deleted by hand
    lone_sidecar.write_text((tmp_path / "episode_000000.json").read_text())

    resumed = EpisodeStore(tmp_path, schema)
    assert resumed.done_indices() == [0, 2, 3] and len(resumed) == 3
    assert 1 not in resumed and 4 not in resumed and 5 not in resumed and 2 in resumed
    assert sorted(resumed.clean_partial()) == sorted([stray, orphan, lone_sidecar])
    assert not stray.exists() and not orphan.exists() and not lone_sidecar.exists()
    assert resumed.done_indices() == [0, 2, 3]
    with pytest.raises(DatasetError, match="episode 4 is not staged; finished episodes: \\[0, 2, 3\\]"):
        resumed.load(4)


def test_a_failed_write_leaves_nothing_behind(tmp_path, schema, monkeypatch):
    store = EpisodeStore(tmp_path, schema)

    def crash(file, arrays):
        file.write(b"partial")
        raise KeyboardInterrupt  # the worker is killed mid-write

    monkeypatch.setattr(episodes, "write_npz", crash)
    with pytest.raises(KeyboardInterrupt):
        store.put(episode_meta(0, "teleop"), synthetic_frames(schema, 20, Source.TELEOP, seed=0))
    assert list(tmp_path.iterdir()) == [] and store.done_indices() == []


def test_put_refuses_duplicates_and_bad_frames(tmp_path, schema):
    store = EpisodeStore(tmp_path, schema)
    frames = synthetic_frames(schema, 20, Source.TELEOP, seed=0)
    store.put(episode_meta(0, "teleop"), frames)
    with pytest.raises(DatasetError, match="episode 0 is already staged"):
        store.put(episode_meta(0, "teleop"), frames)
    replaced = synthetic_frames(schema, 22, Source.TELEOP, seed=1)
    store.put(episode_meta(0, "teleop"), replaced, overwrite=True)
    assert store.load(0).n_frames == 22
    assert store.remove(0) and not store.remove(0) and store.done_indices() == []
    assert list(tmp_path.iterdir()) == []
    store.put(episode_meta(0, "teleop"), frames)
    bad = {**frames, "observation.tactile.raw": frames["observation.tactile.raw"][:, :, :8]}
    with pytest.raises(
        DatasetError, match="episode 1: feature 'observation.tactile.raw' has per-frame shape \\(5, 8, 12, 3\\)"
    ):
        store.put(episode_meta(1, "teleop"), bad)
    assert store.done_indices() == [0]


def test_metadata_is_validated_and_json_friendly(tmp_path):
    with pytest.raises(DatasetError, match="unknown action source 'scripted'"):
        EpisodeMeta(0, "scripted", "grasp", "mug", 0, True)
    with pytest.raises(DatasetError, match="task must be a non-empty"):
        EpisodeMeta(0, "teleop", "", "mug", 0, True)
    store = EpisodeStore(tmp_path)  # no schema: any arrays of one length
    meta = EpisodeMeta(
        2, "controller", "grasp", "mug", 7, np.bool_(True), {"lift_m": np.float32(0.25)}, {"k": np.arange(2)}
    )
    store.put(meta, {"x": np.zeros((3, 2), np.float32)})
    got = store.meta(2)
    assert got.success is True and got.signals == {"lift_m": 0.25} and got.params == {"k": [0, 1]}


def _worker(args: tuple[str, int]) -> int:
    root, index = args
    schema = hand_demos_schema_for(hand_spec("xhand"))
    EpisodeStore(root, schema).put(
        episode_meta(index, "teleop"), synthetic_frames(schema, 20, Source.TELEOP, seed=index)
    )
    return index


def test_worker_processes_share_one_store(tmp_path: Path):
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        assert sorted(pool.map(_worker, [(str(tmp_path), i) for i in range(4)])) == [0, 1, 2, 3]
    assert EpisodeStore(tmp_path).done_indices() == [0, 1, 2, 3]
    assert not list(tmp_path.glob("*.tmp"))


def test_staged_arrays_are_numpys_npz_at_a_faster_zlib_level(tmp_path):
    import io

    from pipeline.data.episodes import write_npz

    rng = np.random.default_rng(0)
    arrays = {"observation.images.wrist": rng.integers(0, 40, (30, 24, 32, 3), dtype=np.uint8),
              "observation.state": rng.standard_normal((30, 12)).astype(np.float32), "action": np.zeros((30, 12))}  # fmt: skip
    numpy_default = io.BytesIO()
    np.savez_compressed(numpy_default, allow_pickle=False, **arrays)
    at_6, at_1 = io.BytesIO(), io.BytesIO()
    write_npz(at_6, arrays, level=6)
    write_npz(at_1, arrays)
    assert at_6.getvalue() == numpy_default.getvalue()  # numpy's own layout, byte for byte
    assert at_1.getvalue() != at_6.getvalue()
    loaded = np.load(io.BytesIO(at_1.getvalue()))
    assert sorted(loaded.files) == sorted(arrays) and all(np.array_equal(loaded[k], v) and loaded[k].dtype == v.dtype for k, v in arrays.items())

"""FastQuantileStats gives LeRobot's statistics bit for bit (dtypes included), and the writer uses it."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np
import pytest
from data_helpers import episode_meta, synthetic_frames
from lerobot.datasets import compute_stats

import pipeline.data.lerobot_stats as lerobot_stats
from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_stats import FastQuantileStats, fast_stats
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.recording import hand_vla_demos_schema_for
from pipeline.data.schema import Source, image_key
from pipeline.sim.hand import hand_spec


def _frames_widening(rng: np.random.Generator, n: int, size: int = 40 * 30) -> list[np.ndarray]:
    """uint8 frames (pixels, 3) whose range widens now and then, as a camera's does when the scene lights up."""
    out = []
    for t in range(n):
        low, high = max(0, 120 - 9 * t), min(256, 130 + 11 * t)
        out.append(rng.integers(low, high, (size, 3), dtype=np.uint8))
    return out


def _run(cls: type, batches: list[np.ndarray], bins: int = 5000) -> dict[str, np.ndarray]:
    stats = cls(num_quantile_bins=bins)
    for b in batches:
        stats.update(b)
    return stats.get_statistics()


def _assert_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert (a[k].dtype, a[k].shape) == (b[k].dtype, b[k].shape), k
        assert a[k].tobytes() == b[k].tobytes(), (k, a[k], b[k])


CASES = {
    "widening frames": lambda rng: _frames_widening(rng, 30),
    "constant frames": lambda rng: [np.full((600, 3), 77, np.uint8)] * 4,
    "black then white": lambda rng: [np.zeros((600, 3), np.uint8), np.full((600, 3), 255, np.uint8), np.zeros((600, 3), np.uint8)],
    "one channel, narrow": lambda rng: [rng.integers(100, 103, (900, 1), dtype=np.uint8) for _ in range(5)],
    "narrowing then wide": lambda rng: _frames_widening(rng, 12)[::-1] + [rng.integers(0, 256, (1200, 3), dtype=np.uint8)],
    "large frames (numpy's sum, not ours)": lambda rng: [rng.integers(0, 256, (70_000, 3), dtype=np.uint8) for _ in range(2)],
    "float vectors (LeRobot's update)": lambda rng: [rng.normal(size=(50, 7)).astype(np.float32) for _ in range(3)],
    "float vectors, one batch": lambda rng: [rng.normal(size=(200, 12)).astype(np.float32)],
    "constant float columns": lambda rng: [np.concatenate([np.full((40, 2), 3.7, np.float32), rng.normal(size=(40, 2)).astype(np.float32)], 1)],
    "integer columns": lambda rng: [rng.integers(0, 4, (60, 3))],
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_fast_stats_equal_lerobots_bit_for_bit(case):
    batches = CASES[case](np.random.default_rng(7))
    _assert_identical(_run(compute_stats.RunningQuantileStats, batches), _run(FastQuantileStats, batches))


def test_rebinning_puts_an_old_bin_centre_on_a_new_edge_where_lerobot_does():
    """2 bins: [0, 2] has a bin centred on 1.5, and widening to [0, 3] puts an edge exactly there."""
    batches = [np.array([[0], [2], [2]], np.uint8), np.array([[3], [0]], np.uint8)]
    _assert_identical(_run(compute_stats.RunningQuantileStats, batches, 2), _run(FastQuantileStats, batches, 2))


def test_an_episodes_feature_stats_are_lerobots_through_the_swap():
    rng = np.random.default_rng(3)
    episode = {"image": rng.integers(0, 256, (8, 3, 20, 30), dtype=np.uint8), "state": rng.normal(size=(25, 12)).astype(np.float32)}
    axes = {"image": ((0, 2, 3), True), "state": (0, False)}
    theirs = {k: compute_stats.get_feature_stats(v, *axes[k]) for k, v in episode.items()}
    with fast_stats():
        assert compute_stats.RunningQuantileStats is FastQuantileStats
        ours = {k: compute_stats.get_feature_stats(v, *axes[k]) for k, v in episode.items()}
    assert compute_stats.RunningQuantileStats is not FastQuantileStats  # restored
    for k in episode:
        _assert_identical(theirs[k], ours[k])


def _video_store(root: Path) -> tuple[EpisodeStore, object]:
    schema = hand_vla_demos_schema_for(hand_spec("xhand"), "wrist", (24, 32))
    store = EpisodeStore(root / "staging", schema)
    for index, n in ((0, 20), (1, 26)):
        frames = synthetic_frames(schema, n, int(Source.POLICY), seed=index)
        frames[image_key("wrist")] = np.stack(_frames_widening(np.random.default_rng(index), n, 24 * 32)).reshape(n, 24, 32, 3)
        store.put(episode_meta(index, "controller"), frames)
    return store, schema


def test_the_writer_computes_lerobots_statistics_faster_with_the_same_result(tmp_path, monkeypatch):
    store, schema = _video_store(tmp_path)
    used = []
    original_update = FastQuantileStats.update
    monkeypatch.setattr(FastQuantileStats, "update", lambda self, batch: used.append(batch.dtype) or original_update(self, batch))
    fast = write_lerobot_dataset(store, tmp_path / "fast", "dexcopilot/stats_test", schema, progress=False)
    assert np.dtype(np.uint8) in used  # the encoder's per-frame updates went through FastQuantileStats
    monkeypatch.setattr(lerobot_stats, "fast_stats", contextlib.nullcontext)
    slow = write_lerobot_dataset(store, tmp_path / "slow", "dexcopilot/stats_test", schema, progress=False)
    assert json.loads((fast / "meta/stats.json").read_text()) == json.loads((slow / "meta/stats.json").read_text())
    episodes = sorted((fast / "meta/episodes").rglob("*.parquet"))
    assert episodes and [p.read_bytes() for p in episodes] == [(slow / p.relative_to(fast)).read_bytes() for p in episodes]

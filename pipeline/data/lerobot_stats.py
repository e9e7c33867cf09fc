"""LeRobot's per-episode statistics, the same numbers without its Python loops over histogram bins.

LeRobot's streaming video encoder keeps per-channel statistics of every frame it encodes
(`compute_stats.RunningQuantileStats`, one `update` per frame): min, max, mean, mean of squares and
a 5000-bin histogram per channel, re-binned in a Python loop over the bins whenever a frame widens
the range. That is ~1 s of one core per episode and camera (181 wrist frames of 96 x 128), and the
write of an episode waits for it.

`FastQuantileStats` gives bit-identical results (dtypes included; `tests/data/test_lerobot_stats.py`
compares it with LeRobot's class on recorded frames and adversarial inputs):
- for `uint8` batches (camera frames) it counts each of the 256 values once per channel, and takes
  the histogram, min, max and sum from the counts. The float32 sum numpy computes is exact here
  (integers below 2**24, whatever the order), so the mean is numpy's. The mean of squares is not
  exact in float32: it is still numpy's own reduction;
- re-binning and quantiles are whole-array numpy operations doing the same float operations, value
  for value, as LeRobot's loops (the counts are integers, so their sums do not depend on order).
Other batches go to LeRobot's `update`. `fast_stats()` swaps the class into LeRobot's module for a
block; the encoder threads look it up there when they start.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
from lerobot.datasets import compute_stats

_EDGE_PAD = 1e-10  # LeRobot's padding of the first histogram's range (a Python float, as there)
_EXACT_FLOAT32_SUM = 2**24  # every integer below it is a float32: a uint8 sum below it is exact in any order


class FastQuantileStats(compute_stats.RunningQuantileStats):
    """`RunningQuantileStats` with the same results and no Python loop over bins."""

    def update(self, batch: np.ndarray) -> None:
        if batch.dtype != np.uint8:
            super().update(batch)
            return
        raw = batch.reshape(-1, batch.shape[-1])
        num_elements, vector_length = raw.shape
        if num_elements == 0 or num_elements * 255 >= _EXACT_FLOAT32_SUM:
            super().update(batch)
            return
        counts = _value_counts(raw)  # (vector_length, 256)
        present = counts > 0
        batch_min = present.argmax(axis=1).astype(np.float32)
        batch_max = (255 - present[:, ::-1].argmax(axis=1)).astype(np.float32)
        sums = (counts @ np.arange(256)).astype(np.float32)  # numpy's float32 sum of the batch, exact (see above)
        batch_mean = np.true_divide(sums, np.intp(num_elements), out=sums, casting="unsafe")  # as np.mean divides it
        batch_mean_of_squares = np.mean(raw.astype(np.float32) ** 2, axis=0)
        if self._count == 0:
            self._mean, self._mean_of_squares = batch_mean.copy(), batch_mean_of_squares.copy()
            self._min, self._max = batch_min, batch_max
            self._histograms = [np.zeros(self._num_quantile_bins) for _ in range(vector_length)]
            self._bin_edges = [
                np.linspace(self._min[i] - _EDGE_PAD, self._max[i] + _EDGE_PAD, self._num_quantile_bins + 1)
                for i in range(vector_length)
            ]  # fmt: skip
        else:
            if vector_length != self._mean.size:
                raise ValueError("The length of new vectors does not match the initialized vector length.")
            max_changed, min_changed = np.any(batch_max > self._max), np.any(batch_min < self._min)
            self._max, self._min = np.maximum(self._max, batch_max), np.minimum(self._min, batch_min)
            if max_changed or min_changed:
                self._adjust_histograms()
        self._count += num_elements
        self._mean += (batch_mean - self._mean) * (num_elements / self._count)
        self._mean_of_squares += (batch_mean_of_squares - self._mean_of_squares) * (num_elements / self._count)
        values = np.arange(256, dtype=np.float32)
        for i in range(vector_length):
            self._histograms[i] += _bin_counts(values[present[i]], counts[i, present[i]], self._bin_edges[i])

    def _adjust_histograms(self) -> None:
        bins = self._num_quantile_bins
        for i in range(len(self._histograms)):
            old_edges, old_hist = self._bin_edges[i], self._histograms[i]
            padding = (self._max[i] - self._min[i]) * _EDGE_PAD
            new_edges = np.linspace(self._min[i] - padding, self._max[i] + padding, bins + 1)
            old_centers = (old_edges[:-1] + old_edges[1:]) / 2
            full = old_hist > 0
            bin_idx = np.clip(np.searchsorted(new_edges, old_centers[full]) - 1, 0, bins - 1)
            self._histograms[i] = np.bincount(bin_idx, weights=old_hist[full], minlength=bins).astype(np.float64)
            self._bin_edges[i] = new_edges

    def _compute_quantiles(self) -> list[np.ndarray]:
        edges = np.stack(self._bin_edges)
        cumsum = np.cumsum(np.stack(self._histograms), axis=1)
        rows = np.arange(edges.shape[0])
        bins = cumsum.shape[1]
        results = []
        for q in self._quantile_list:
            target_count = q * self._count
            idx = (cumsum < target_count).sum(axis=1)  # np.searchsorted(cumsum[i], target, "left") for each row
            inner = np.clip(idx, 1, bins - 1)
            count_before = cumsum[rows, inner - 1]
            count_in_bin = cumsum[rows, inner] - count_before
            lower = edges[rows, inner]
            with np.errstate(divide="ignore", invalid="ignore"):
                fraction = (target_count - count_before) / count_in_bin
                interpolated = lower + fraction * (edges[rows, inner + 1] - lower)
            at_edge = np.where(idx == 0, edges[:, 0], np.where(idx >= bins, edges[:, -1], lower))
            interpolate = (idx > 0) & (idx < bins) & (count_in_bin != 0)
            # LeRobot gathers one scalar per row: edges' dtype where a row ends on an edge, float64 where it interpolates
            results.append(np.where(interpolate, interpolated, at_edge) if interpolate.any() else at_edge)
        return results


@contextlib.contextmanager
def fast_stats() -> Iterator[None]:
    """Make LeRobot's statistics (`compute_episode_stats`, the streaming video encoder) use `FastQuantileStats` in this block."""
    original = compute_stats.RunningQuantileStats
    compute_stats.RunningQuantileStats = FastQuantileStats
    try:
        yield
    finally:
        compute_stats.RunningQuantileStats = original


def _value_counts(raw: np.ndarray) -> np.ndarray:
    """counts[i, v]: how many rows of the uint8 array `raw` have value v in column i."""
    columns = raw.shape[1]
    flat = raw.astype(np.intp) + np.arange(columns) * 256
    return np.bincount(flat.ravel(), minlength=columns * 256).reshape(columns, 256)


def _bin_counts(values: np.ndarray, counts: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """`np.histogram` of `counts[j]` copies of each `values[j]` over `edges`: numpy's half-open bins, the last closed."""
    bins = edges.shape[0] - 1
    k = edges.searchsorted(values, side="right") - 1
    k[values == edges[-1]] = bins - 1
    keep = (k >= 0) & (k < bins)
    return np.bincount(k[keep], weights=counts[keep], minlength=bins)

"""An env observation whose taxels are read from the simulator only when something asks for them.

A policy that replans a chunk every few ticks (a VLA) reads the taxels on those ticks only, and an
evaluation that keeps no frames reads them nowhere else but while the object is held. Reading them
is ~5-7 % of such a rollout, so `DexEnv.defer_tactile` makes the env hand out an `Observation`: its
other arrays as usual, the taxels read on the first access to any of them. The values are the ones an
eager read gives, because they are read from the same state: the env expires the observation when it
steps or resets, and reading a part nobody read before then raises `StaleObservationError` instead of
returning the next state's taxels.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from pipeline.errors import DexcopilotError

DEFERRED: Any = object()  # the placeholder of a part not read yet (it keeps the keys' order)


class StaleObservationError(DexcopilotError, RuntimeError):
    """A deferred part of an observation read after the env stepped on."""


class Observation(Mapping[str, np.ndarray]):
    """An env observation (a read-only mapping of arrays) with parts read on first access.

    values: every key in the env's order, the deferred ones holding `DEFERRED`; reader: gives the deferred
    parts from the simulator's present state (run at most once); time_s: the observation's env time.
    """

    __slots__ = ("_values", "_reader", "_stale", "time_s")

    def __init__(self, values: dict[str, Any], reader: Callable[[], Mapping[str, np.ndarray]], time_s: float) -> None:
        self._values, self._reader, self._stale, self.time_s = values, reader, False, time_s

    def __getitem__(self, key: str) -> np.ndarray:
        value = self._values[key]
        if value is DEFERRED:
            self._read(key)
            value = self._values[key]
        return value

    def __contains__(self, key: object) -> bool:
        return key in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def deferred(self) -> tuple[str, ...]:
        """The keys not read yet."""
        return tuple(k for k, v in self._values.items() if v is DEFERRED)

    def expire(self) -> None:
        """The simulator is about to move on: what was not read can no longer be."""
        if self._reader is not None:
            self._stale, self._reader = True, None

    def _read(self, key: str) -> None:
        if self._stale:
            raise StaleObservationError(
                f"observation of t = {self.time_s:.3f} s: {key!r} was deferred and the env has stepped since, so it can no "
                f"longer be read; read it before the next env.step(), or set env.defer_tactile = False"
            )
        self._values.update(self._reader())
        self._reader = None

    def __repr__(self) -> str:
        return f"Observation(t={self.time_s:.3f}, keys={list(self._values)}, deferred={list(self.deferred())})"

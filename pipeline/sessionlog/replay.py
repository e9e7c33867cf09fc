"""Replays a recorded session's VR stream as an operator input, tick for tick (OperatorInput protocol)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pipeline.sessionlog.reader import read_vr_samples
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, OperatorView, VRSample


class ReplayInput:
    """Each `read` returns the next recorded VR tick of the log at `path`: its sample, or None where the
    recording loop had no fresh sample (so the replaying loop holds the arm at the same ticks).

    After the last recorded tick (`done`), it keeps returning the last recorded sample with both
    buttons released, so the arm holds and the hand keeps its last target; each of those repeats
    advances `seq` by one and `t` by one VR period, as a live controller held still would. A log
    with no sample at all replays None forever after its ticks. `view` is ignored: a replay does not
    react to the scene.
    """

    rate_hz: float = VR_RATE_HZ

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.entries: list[tuple[float, VRSample | None]] = read_vr_samples(self.path)
        self._next = 0
        self._last: VRSample | None = next((s for _, s in reversed(self.entries) if s is not None), None)
        self._held = 0

    @property
    def done(self) -> bool:
        """Every recorded tick has been returned."""
        return self._next >= len(self.entries)

    def read(self, view: OperatorView | None = None) -> VRSample | None:
        if not self.done:
            sample = self.entries[self._next][1]
            self._next += 1
            return sample
        if self._last is None:
            return None
        self._held += 1
        return dataclasses.replace(
            self._last, t=self._last.t + self._held / self.rate_hz, seq=self._last.seq + self._held, buttons=Buttons()
        )

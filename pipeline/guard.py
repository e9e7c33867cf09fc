"""The finite-value contract at every boundary: a command that is not finite (or has the wrong shape)
is rejected, the last good one is held, and the rejection is counted by who sent it.

The env applies it to every command it receives; the policy slots and the operator inputs apply the
same guard to what they produce, so a NaN never reaches the IK, a joint target or a dataset.
"""

from __future__ import annotations

from collections import Counter

import numpy as np


def finite(value: object, shape: tuple[int, ...] | None = None) -> bool:
    """True when `value` is a numeric array of `shape` (if given) with no NaN or Inf."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return (shape is None or a.shape == tuple(shape)) and bool(np.isfinite(a).all())


class CommandGuard:
    """Passes good commands through and holds the last good one instead of a bad one.

    `rejected` counts rejections by source name (e.g. "hand", "arm", "policy:lstm").
    """

    def __init__(self) -> None:
        self.rejected: Counter[str] = Counter()
        self._last: dict[str, np.ndarray] = {}

    def __call__(self, source: str, value: object, shape: tuple[int, ...], hold: np.ndarray | None = None) -> np.ndarray | None:
        """`value` as float array if finite and of `shape`; else the last good value from `source`
        (or `hold`, or None when there is none yet), counting the rejection."""
        if finite(value, shape):
            good = np.asarray(value, dtype=float)
            self._last[source] = good
            return good
        self.rejected[source] += 1
        return self._last.get(source, hold)

    def counts(self) -> dict[str, int]:
        return dict(sorted(self.rejected.items()))

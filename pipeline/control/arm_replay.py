"""Open-loop replay of recorded arm joint targets as an ArmPolicy (e.g. a dataset episode's arm actions)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pipeline.errors import ConfigError
from pipeline.sim.hands.spec import HandSpec


class ReplayArmPolicy:
    """Returns the recorded (T, 6) joint targets one tick at a time, then holds the last one.

    It does not look at the scene: replaying a recorded episode in the same seeded scene reproduces
    the recording (the env is deterministic), a changed scene shows what open-loop execution misses.
    """

    name = "replay"

    def __init__(self, targets: np.ndarray) -> None:
        targets = np.asarray(targets, dtype=float)
        if targets.ndim != 2 or targets.shape[1] != 6 or len(targets) == 0:
            raise ConfigError(f"replay arm policy needs (T >= 1, 6) joint targets, got shape {targets.shape}")
        if not np.isfinite(targets).all():
            raise ConfigError("replay arm policy: the recorded joint targets hold NaN or Inf")
        self.targets = targets
        self.reset()

    @property
    def done(self) -> bool:
        """Every recorded target has been returned."""
        return self._next >= len(self.targets)

    def reset(self, seed: int | None = None) -> None:
        self._next = 0

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        q = self.targets[min(self._next, len(self.targets) - 1)]
        self._next += 1
        return q.copy()


def make_policy(hand: HandSpec, dt: float, seed: int = 0, targets: np.ndarray | str | Path | None = None) -> ReplayArmPolicy:
    """Registry factory (`replay`): `targets` is a (T, 6) array or an `.npy` file of one."""
    if targets is None:
        raise ConfigError("replay arm policy needs `targets`: a (T, 6) array or an .npy file of arm joint targets")
    return ReplayArmPolicy(np.load(targets) if isinstance(targets, (str, Path)) else targets)

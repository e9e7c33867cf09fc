"""One seed in params.yaml drives everything: named, independent random streams derived from it."""

from __future__ import annotations

import zlib

import numpy as np


def seed_sequence(seed: int, *names: str | int) -> np.random.SeedSequence:
    """A SeedSequence unique to (seed, names), stable across runs and machines."""
    keys = [zlib.crc32(n.encode()) if isinstance(n, str) else int(n) for n in names]
    return np.random.SeedSequence([int(seed), *keys])


def rng(seed: int, *names: str | int) -> np.random.Generator:
    """A numpy Generator for the stream named by `names` under the project seed."""
    return np.random.default_rng(seed_sequence(seed, *names))


def derive_seed(seed: int, *names: str | int) -> int:
    """A 31-bit integer seed for libraries that take an int (torch, env.reset)."""
    return int(seed_sequence(seed, *names).generate_state(1)[0] & 0x7FFFFFFF)

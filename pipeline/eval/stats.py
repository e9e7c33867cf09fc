"""Statistics for success rates: Wilson score intervals, McNemar's exact test for paired trials, Holm's correction."""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95% (by default) Wilson score interval of a binomial success rate."""
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    denom = 1 + z**2 / trials
    centre = (p + z**2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def rate_summary(successes: int, trials: int) -> dict[str, float | int]:
    lo, hi = wilson_interval(successes, trials)
    return {"success": successes, "trials": trials, "rate": round(successes / trials, 4) if trials else 0.0,
            "ci95_low": round(lo, 4), "ci95_high": round(hi, 4)}  # fmt: skip


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pairs of a paired comparison: `b` trials where
    only the first policy succeeded, `c` where only the second did (binomial test of b against n = b + c, p = 1/2)."""
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got b={b}, c={c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2 * tail)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order (reject where adjusted p < alpha)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def paired_comparison(first: Mapping[Hashable, bool], second: Mapping[Hashable, bool]) -> dict[str, float | int]:
    """McNemar's exact test of two policies on the same trials (`trial key -> success`; only keys both ran count)."""
    keys = sorted(set(first) & set(second), key=repr)
    b = sum(bool(first[k]) and not second[k] for k in keys)
    c = sum(bool(second[k]) and not first[k] for k in keys)
    return {"pairs": len(keys), "only_first": b, "only_second": c, "p_value": mcnemar_exact(b, c)}

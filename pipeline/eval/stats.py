"""Statistics for success rates: Wilson score intervals."""

from __future__ import annotations

import math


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

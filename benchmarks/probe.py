"""The machine probe every benchmark report carries: how fast this host is right now."""

from __future__ import annotations

import platform
import statistics
import time
from datetime import datetime, timezone


def machine_probe_us() -> float:
    """Median time of a tiny numpy matmul on this core (us): the host's speed varies, so every
    report carries this probe (2.1 us on an unloaded machine of this kind, 3.5 us on a slow spell)."""
    import numpy as np

    a = np.zeros((3, 3))
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(20000):
            a @ a
        runs.append((time.perf_counter() - t0) / 20000 * 1e6)
    return round(statistics.median(runs), 3)


def machine_info(probe_us: float) -> dict:
    """A report's `machine` entry: Python, the probe taken before the measurements and one taken now, the time."""
    return {"python": platform.python_version(), "probe_us": probe_us, "probe_us_after": machine_probe_us(),
            "when": datetime.now(timezone.utc).isoformat(timespec="seconds")}  # fmt: skip

"""The handheld grasp evaluation report: success per hand policy and split, grasp force, slip, per-object table."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.reports.success import bar_chart, figure, fraction_table, group, save, success_rates

NOTE = "handheld mode with the simulated operator model; every figure depends on that model"
COLOURS = {"force_adaptive": "#4c72b0", "hand_teleop": "#dd8452", "lstm": "#55a868"}


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Trial rows (policy, split, object, success, hold_force_n, hold_slip_mm, ...) -> the metrics report."""
    key = lambda r: f"{r['policy']}/{r['split']}"  # noqa: E731
    summary = {}
    for k, rate in success_rates(rows, key).items():
        held = [r for r in group(rows, key)[k] if r["success"]]
        summary[k] = rate | {
            "sim_unstable": sum(bool(r.get("sim_unstable")) for r in group(rows, key)[k]),
            "mean_grasp_force_n": round(float(np.mean([r["hold_force_n"] for r in held])), 3) if held else None,
            "median_slip_mm": round(float(np.median([r["hold_slip_mm"] for r in held])), 3) if held else None,
        }
    table = fraction_table(rows, lambda r: r["object"], lambda r: r["policy"])
    unstable = {o: sum(bool(r.get("sim_unstable")) for r in rs) for o, rs in group(rows, lambda r: r["object"]).items()}
    return {"summary": summary, "per_object": table, "sim_unstable_by_object": {o: n for o, n in sorted(unstable.items()) if n},
            "trials": list(rows), "note": NOTE}  # fmt: skip


def plot(report: dict[str, Any], path: str | Path) -> Path:
    """Success per policy and split with Wilson 95% intervals."""
    bars = {k.replace("/", "\n"): v for k, v in report["summary"].items()}
    fig, (ax,) = figure(1, 1.3 * len(bars) + 2)
    bar_chart(ax, bars, [COLOURS.get(k.split("/")[0], "grey") for k in report["summary"]], "grasp success (95% CI)")
    ax.set_title("Handheld grasp, simulated operator")
    return save(fig, path)

"""The `teleop_demo` report: pick-and-place success per variant, timing, and the operator-time model's
trajectories/hour/person and workload (a simulated operator model, not people)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pipeline.config import OperatorTimeModel
from pipeline.data.episodes import EpisodeMeta
from pipeline.eval.stats import rate_summary
from pipeline.operators.workload import Attempt, compare
from pipeline.reports.collection import rejected_summary
from pipeline.reports.success import bar_chart, figure, fraction_table, save
from pipeline.rollout.pick_place import VARIANT_LABELS
from pipeline.rollout.teleop_demo import TeleopDemoRun

NOTE = "operator = simulated VR operator model; success = object at rest inside the target region, hand let go"
COLOURS = ("tab:green", "tab:orange")


def variant_report(metas: list[EpisodeMeta], rejected: list[dict[str, Any]]) -> dict[str, Any]:
    """Success counts a rejected session (unstable physics) as a failed one; timings are of the others."""
    rows = [{"success": m.success, "object": m.object_name} for m in metas] + [{"success": False, "object": r["object_name"]} for r in rejected]
    p = [m.params for m in metas]
    return {
        "success": rate_summary(sum(m.success for m in metas), len(rows)),
        "rejected": rejected_summary(rejected),
        "mean_duration_s": round(float(np.mean([x["duration_s"] for x in p])), 3),
        "mean_attempts": round(float(np.mean([x["attempts"] for x in p])), 3),
        "gave_up": int(sum(x["gave_up"] for x in p)),
        "active_fraction": round(float(np.sum([x["active_s"] for x in p]) / np.sum([x["duration_s"] for x in p])), 4),
        "commanded_dof": int(p[0]["dof"]),
        "by_object": fraction_table(rows, lambda r: r["object"]),
    }


def attempts(metas: list[EpisodeMeta]) -> list[Attempt]:
    """The sessions as operator-time attempts (active time capped at the duration, as measured)."""
    return [Attempt(duration_s=m.params["duration_s"], success=m.success, active_s=min(m.params["active_s"], m.params["duration_s"]), dof=m.params["dof"]) for m in metas]


def report(run: TeleopDemoRun, model: OperatorTimeModel, session_hours: float, seed: int) -> dict[str, Any]:
    out: dict[str, Any] = {
        "variants": {v: variant_report(ms, run.rejected.get(v, [])) for v, ms in run.metas.items()},
        "collection": run.collection,
        "mcap_roundtrip": run.mcap_roundtrip,
    }
    if set(run.metas) == {"shared", "full"}:
        c = compare(attempts(run.metas["shared"]), attempts(run.metas["full"]), model, session_hours, seed)
        keys = ("trajectories_per_hour", "mean_time_per_trajectory_s", "time_split_s", "fatigue_end", "workload")
        out["operator_time"] = {
            "source": c["source"], "ratio_shared_over_full": c["ratio_trajectories_per_hour"],
            **{v: {k: c[v][k] for k in keys} for v in ("shared", "full")}, "paper": "beside the paper's in reports/summary.md",
        }  # fmt: skip
    out["log_bytes"] = run.log_bytes
    out["note"] = NOTE
    return out


def plot(report: dict[str, Any], path: str | Path) -> Path:
    """Success per variant (95% CI, the 80% target) beside the modelled trajectories/hour/person."""
    variants = list(report["variants"])
    labels = [VARIANT_LABELS[v] for v in variants]
    fig, axes = figure(2, 4.0, 3.2)
    bar_chart(axes[0], {label: report["variants"][v]["success"] for label, v in zip(labels, variants)}, COLOURS, "pick-and-place success")
    axes[0].axhline(0.8, color="grey", ls="--", lw=1, label="80 % target")
    axes[0].legend(loc="lower right", fontsize=8)
    if "operator_time" in report:
        ot = report["operator_time"]
        axes[1].bar(labels, [ot[v]["trajectories_per_hour"] for v in variants], color=COLOURS[: len(variants)])
        axes[1].set_ylabel("trajectories / hour / person")
        axes[1].set_title("simulated operator model", fontsize=9)
        axes[1].tick_params(axis="x", labelsize=8)
    return save(fig, path, dpi=110)

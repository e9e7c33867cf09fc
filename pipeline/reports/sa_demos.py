"""The `sa_demos` report: every attempt, what was kept, why sessions failed, the copilot's grasps, the
replay gate, and teleop_demo's per-variant success and operator-time model (a simulated operator
model, not people)."""

from __future__ import annotations

from collections import Counter
from typing import Any

from pipeline.config import OperatorTimeModel
from pipeline.eval.stats import rate_summary
from pipeline.reports import teleop_demo
from pipeline.rollout.teleop_demo import TeleopDemoRun

NOTE = (
    "operator = simulated VR operator model (pipeline/operators/vr_operator.py); shared autonomy's hand = DexGrasp-VLA "
    "deciding from the wrist camera and touch; success = object at rest inside the target region, hand let go"
)


def failure_cause(row: dict[str, Any]) -> str:
    """Why a session failed, from what the operator did: unstable physics, gave up after failed grasps or a
    drop, ran out of time in some phase, or finished without the object in the region."""
    if row["success"]:
        return "placed"
    if row["rejected"]:
        return f"rejected: {row['rejected']}"
    if row.get("gave_up"):
        return "operator gave up (grasp failed or object dropped)"
    if row.get("phase") not in ("done", None):
        return f"out of time while the operator was in phase '{row['phase']}'"
    return "finished, object not at rest in the region"


def attempts_report(rows: list[dict[str, Any]], successes_per_object: int) -> dict[str, Any]:
    """Sessions run and kept, per object, failure causes, and the hand's grasps: the share of sessions whose
    first grasp held (the operator lifted on the first attempt and never retried) and grasps per session."""
    objects = sorted({r["object"] for r in rows})
    kept = {o: sum(r["success"] for r in rows if r["object"] == o) for o in objects}
    ran = {o: sum(r["object"] == o for r in rows) for o in objects}
    first = [r for r in rows if not r["rejected"] and r.get("operator_attempts") is not None]
    first_held = sum(1 for r in first if r["operator_attempts"] == 1 and r["held"])
    return {
        "attempts": len(rows), "kept": sum(kept.values()), "success": rate_summary(sum(kept.values()), len(rows)),
        "objects_complete": sum(kept[o] >= successes_per_object for o in objects), "objects": len(objects),
        "per_object": {o: {"kept": kept[o], "attempts": ran[o]} for o in objects},
        "failure_causes": dict(Counter(failure_cause(r) for r in rows if not r["success"]).most_common()),
        "grasp": {"first_grasp_held": rate_summary(first_held, len(first)),
                  "operator_attempts_per_session": round(sum(r["operator_attempts"] for r in first) / max(len(first), 1), 3)},
        "sides": dict(Counter(str(r["target_side"]) for r in rows if r["success"])),
    }  # fmt: skip


def report(run: TeleopDemoRun, rows: dict[str, list[dict[str, Any]]], replay: dict[str, Any], model: OperatorTimeModel,
           session_hours: float, seed: int, successes_per_object: int) -> dict[str, Any]:  # fmt: skip
    out = teleop_demo.report(run, model, session_hours, seed)
    out["attempts"] = {v: attempts_report(r, successes_per_object) for v, r in rows.items()}
    out["replay_gate"] = replay
    out["attempt_rows"] = rows
    out["note"] = NOTE
    return out


plot = teleop_demo.plot

"""The whole DAG's cost -> reports/bench/dag.json: the wall time of each stage, from the `wall_time_s`
every stage and benchmark stamps on its report, their total, and the machine probe.

A stage `dvc repro` skipped (cached) keeps the report, and so the time, of the run that last made it:
after a full `dvc repro` on a fresh clone every figure is of that run. DVC's own work between stages
is not counted: about 2-5 s per stage on this machine kind (measured on the smoke DAG: 108 s over its 24
stages on a slow spell, ~67 s over 26 on a fast one; most of it re-reading and re-writing the whole
dvc.lock round-trip after every stage; docs/dag_budget.md).
"""

from __future__ import annotations

import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

from benchmarks.probe import machine_probe_us
from pipeline import dvcfile, paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.reports.summary import BUDGET_S

SELF = ("bench_dag", "report")  # the stages that read this report run after it


def report_of(stage: dict, name: str = "") -> str | None:
    """The full report of a dvc.yaml stage: the report beside its headline metrics file (pipeline/paths.py)."""
    pairs = {v.metrics: v.report for v in paths.all_reports([name])}
    for m in stage.get("metrics", []):
        m = next(iter(m)) if isinstance(m, dict) else m
        if m in pairs:
            return pairs[m]
    return None


def stage_times(dvc_yaml: str | Path = "dvc.yaml") -> tuple[dict[str, dict], list[str]]:
    stages = dvcfile.stages(dvc_yaml)
    times, missing = {}, []
    for name, stage in stages.items():
        if name in SELF:
            continue
        report = report_of(stage, name)
        path = Path(report) if report else None
        if path is None or not path.is_file() or "wall_time_s" not in (r := json.loads(path.read_text())):
            missing.append(name)
            continue
        times[name] = {"wall_time_s": float(r["wall_time_s"]), "report": report}
    return times, missing


def main() -> None:
    times, missing = stage_times(sys.argv[1] if len(sys.argv) > 1 else "dvc.yaml")
    total = round(sum(t["wall_time_s"] for t in times.values()), 1)
    ranked = sorted(times, key=lambda s: -times[s]["wall_time_s"])
    report = {
        "stages": times,
        "total_wall_time_s": total,
        "total_wall_time_min": round(total / 60, 1),
        "budget_s": BUDGET_S,
        "within_budget": total <= BUDGET_S,
        "share": {s: round(times[s]["wall_time_s"] / total, 3) for s in ranked} if total else {},
        "stages_without_time": missing,
        "notes": __doc__.split("\n\n", 1)[1].strip().replace("\n", " "),
        "machine": {"python": platform.python_version(), "probe_us": machine_probe_us(),
                    "when": datetime.now(timezone.utc).isoformat(timespec="seconds")},  # fmt: skip
    }
    if missing:
        print(f"warning: no wall_time_s for {missing}", file=sys.stderr)
    report["wall_time_s"] = wall_time_s()
    write_report(report, paths.BENCH_DAG.report, paths.BENCH_DAG.metrics, ("total_wall_time_s", "within_budget"))
    print(f"{total / 60:.1f} min over {len(times)} stages; slowest: " + ", ".join(f"{s} {times[s]['wall_time_s']:.0f} s" for s in ranked[:3]))


if __name__ == "__main__":
    exit_on_error(main)

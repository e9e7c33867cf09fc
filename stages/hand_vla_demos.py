"""Stage `hand_vla_demos`: the LSTM expert (models/lstm_hand) grasps in handheld clutter, approach
included, as the LeRobot dataset data/hand_vla_demos (wrist camera video, instruction, hand state,
effort, tactile, actions at 30 Hz; paper: 180 successful grasps over 60 objects).

Attempts run in rounds until every target object has its successes or its attempt cap; each is
staged in data/staging/hand_vla_demos as it finishes (failures too: a rerun resumes and the report
counts every outcome). Writes reports/hand_vla_demos/ (report.json: the LSTM's success per object,
every attempt; metrics.json: the headline).
"""

from __future__ import annotations

import json
import statistics
from dataclasses import asdict

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.stats import rate_summary
from pipeline.parallel import worker_count
from pipeline.paths import HAND_VLA_DEMOS, HAND_VLA_DEMOS_REPORTS
from pipeline.reports.collection import rejected_summary
from pipeline.reports.success import success_rates
from pipeline.rollout.hand_vla_demo import VLADemoCollection, collect_hand_vla_demos
from stages._common import parse

NOTE = ("success = the target grasped, lifted >= 8 cm and held to the end of the hold, physics stable; in clutter, "
        "by the LSTM on the simulated handheld operator's pre-grasp (a model of a person, not a person)")  # fmt: skip
HEADLINE = ("episodes", "success_rate.rate", "objects_complete")


def report_of(run: VLADemoCollection, successes_per_object: int) -> dict:
    """Headline counts, the LSTM's success rate (Wilson 95%) over every attempt, over the first round
    alone (every object equally often: retries of hard objects weigh on the overall rate) and per
    object, and the objects that missed their successes."""
    per_object = success_rates(run.attempts, lambda r: r["object"])
    first = [r for r in run.attempts if r["attempt"] < successes_per_object]
    missed = [o for o in run.targets if per_object[o]["success"] < successes_per_object]
    rates = [per_object[o]["rate"] for o in run.targets]
    successes = sum(r["success"] for r in run.attempts)
    return {
        "episodes": run.dataset["episodes"], "frames": run.dataset["frames"], "attempts": len(run.attempts), "successes": successes,
        "success_rate": rate_summary(successes, len(run.attempts)),
        "first_round": rate_summary(sum(r["success"] for r in first), len(first)),
        "per_object_rate": {"min": min(rates), "median": statistics.median(rates), "max": max(rates)},
        "objects": len(run.targets), "objects_complete": len(run.targets) - len(missed), "objects_missed": missed,
        "per_object": per_object, "frames_per_source": run.dataset.get("frames_per_source", {}),
        "rejected": rejected_summary(run.rejected), "collection": run.collection, "attempt_rows": run.attempts, "note": NOTE,
    }  # fmt: skip


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.hand_vla_demos
    card = {"description": __doc__.strip(), "params": {"seed": params.seed, "hand_vla_demos": asdict(cfg), "sim": asdict(params.sim),
            "operator": params.hand_demos.ranges("operator")}, "note": NOTE}  # fmt: skip
    run = collect_hand_vla_demos(params, HAND_VLA_DEMOS, card, worker_count(cfg.workers))
    report = report_of(run, cfg.successes_per_object) | {"wall_time_s": wall_time_s()}
    write_report(report, HAND_VLA_DEMOS_REPORTS.report, HAND_VLA_DEMOS_REPORTS.metrics, HEADLINE)
    print(json.dumps({k: v for k, v in report.items() if k not in ("per_object", "attempt_rows")}))


if __name__ == "__main__":
    exit_on_error(main)

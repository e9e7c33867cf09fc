"""Stage `hand_demos`: force-adaptive controller + simulated hand-teleop grasp demos in handheld mode,
as the LeRobot dataset data/hand_demos (paper: 68 + 150 episodes over 60 objects).

Episodes are staged in data/staging/hand_demos as they finish (kept across interruptions: a rerun
resumes), then written as one LeRobot v3 dataset, validated before it replaces the previous one.
"""

from __future__ import annotations

import json
from dataclasses import asdict

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.paths import HAND_DEMOS, HAND_DEMOS_REPORTS
from pipeline.reports.collection import collection_report
from pipeline.rollout.hand_demo import collect_hand_demos
from stages._common import parse

NOTE = "success = grasped and lifted >= 8 cm at the end of the hold; operators are simulated models"
HEADLINE = ("episodes", "success_by_source.controller.rate", "success_by_source.teleop.rate")


def main() -> None:
    _, params = parse(__doc__)
    card = {"description": __doc__.strip(), "params": {"seed": params.seed, "hand_demos": asdict(params.hand_demos), "sim": asdict(params.sim)},
            "note": "teleop episodes come from a simulated hand-teleoperation operator model"}  # fmt: skip
    run = collect_hand_demos(params, HAND_DEMOS, card, worker_count(params.hand_demos.workers))
    report = collection_report(run.metas, run.rejected, run.dataset, run.collection, NOTE)
    report["wall_time_s"] = wall_time_s()
    write_report(report, HAND_DEMOS_REPORTS.report, HAND_DEMOS_REPORTS.metrics, HEADLINE)
    print(json.dumps(report))


if __name__ == "__main__":
    exit_on_error(main)

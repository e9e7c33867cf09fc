"""Stage `grasp_check`: scripted handheld lift-and-hold of every catalog object (reports/sim/grasp_check.json)."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.artifacts import write_json
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.paths import CATALOG, GRASP_CHECK_REPORT
from pipeline.rollout.grasp_check import run_grasp_check
from stages._common import parse


def main() -> None:
    _, params = parse(__doc__)
    report = run_grasp_check(params.sim, Path(CATALOG), params.grasp_check, params.seed, worker_count(params.grasp_check.workers))
    write_json(GRASP_CHECK_REPORT, report)
    print(json.dumps(report["summary"]))


if __name__ == "__main__":
    exit_on_error(main)

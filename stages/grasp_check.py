"""Stage `grasp_check`: scripted handheld lift-and-hold of every catalog object (reports/grasp_check/).

Finished trials are kept in data/staging/grasp_check: an interrupted check resumes.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.paths import CATALOG, GRASP_CHECK, GRASP_CHECK_STAGING
from pipeline.rollout.grasp_check import run_grasp_check
from stages._common import parse

HEADLINE = ("summary.held_fraction", "summary.sim_unstable")


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.grasp_check
    report = run_grasp_check(params.sim, Path(CATALOG), cfg, params.seed, worker_count(cfg.workers), GRASP_CHECK_STAGING)
    report["wall_time_s"] = wall_time_s()
    write_report(report, GRASP_CHECK.report, GRASP_CHECK.metrics, HEADLINE)
    print(json.dumps(report["summary"]))


if __name__ == "__main__":
    exit_on_error(main)

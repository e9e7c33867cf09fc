"""Stage `grasp_check`: scripted handheld lift-and-hold of every catalog object (reports/sim/grasp_check.json)."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.sim.grasp_check import run_grasp_check, write_report
from stages._common import out, parse, workers
from stages.objects import CATALOG

REPORT = "reports/sim/grasp_check.json"


def main() -> None:
    _, params = parse(__doc__)
    report = run_grasp_check(params.sim, Path(CATALOG), params.grasp_check, params.seed, workers(params.grasp_check.workers))
    write_report(report, out(REPORT))
    print(json.dumps(report["summary"]))


if __name__ == "__main__":
    main()

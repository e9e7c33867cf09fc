"""Stage `report`: every result of the paper beside ours (pipeline/reports/paper.py lists the rows).

Reads the report of each stage that produces a row, where that stage has run, and the DAG's cost
(reports/bench/dag.json). Writes reports/summary.json (rows, n, Wilson 95% intervals, McNemar/Holm
directions), reports/summary.metrics.json (headline: counts and each measured figure),
reports/summary.md, reports/summary.png (ours beside the paper) and reports/summary_rows.csv
(for `dvc plots diff`). Rows whose stage has not produced them say `missing`.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.artifacts import wall_time_s, write_json
from pipeline.errors import exit_on_error
from pipeline.paths import BENCH_DAG, SUMMARY, SUMMARY_MD, SUMMARY_PLOT, SUMMARY_ROWS, report_of_stage
from pipeline.reports.paper import PAPER_ROWS, PIPELINE_ROWS
from pipeline.reports.summary import build, markdown, metrics, plot, write_rows_csv
from stages._common import parse

SOURCE_STAGES = sorted({r.stage for r in (*PAPER_ROWS, *PIPELINE_ROWS)})


def main() -> None:
    parse(__doc__)
    reports = {}
    for stage in SOURCE_STAGES:  # a stage not in the DAG yet has no report: its rows read `missing`
        path = Path(report_of_stage(stage).report)
        if path.is_file():
            reports[stage] = json.loads(path.read_text())
    dag = Path(BENCH_DAG.report)
    summary = build(reports, json.loads(dag.read_text()) if dag.is_file() else None)
    summary["wall_time_s"] = wall_time_s()
    write_json(SUMMARY.report, summary)
    write_json(SUMMARY.metrics, metrics(summary))
    Path(SUMMARY_MD).write_text(markdown(summary))
    plot(summary, SUMMARY_PLOT)
    write_rows_csv(summary, SUMMARY_ROWS)
    c = summary["counts"]
    print(f"{c['measured']}/{c['paper_rows']} paper rows measured, {c['missing']} missing; wrote {SUMMARY_MD}")


if __name__ == "__main__":
    exit_on_error(main)

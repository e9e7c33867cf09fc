"""Stage `lstm_hand_eval`: the LSTM in the hand slot in handheld mode against the force-adaptive
controller and simulated hand teleop, on the same seeded trials, on hand_train and unseen objects.

Writes reports/lstm_hand_eval/ (metrics.json: success per policy and split; report.json: Wilson 95%
intervals, grasp force, slip, per-object table, every trial; success.png). Finished trials are kept
in data/staging/lstm_hand_eval: an interrupted evaluation resumes. Figures depend on the simulated
operator model.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.hand_grasp import Contender, baselines, evaluate
from pipeline.parallel import worker_count
from pipeline.paths import CATALOG, LSTM_HAND_EVAL, LSTM_HAND_EVAL_PLOT, LSTM_HAND_EVAL_STAGING, LSTM_HAND_MODEL
from pipeline.reports.hand_grasp import plot, summarise
from stages._common import parse

HEADLINE = tuple(f"summary.{p}/{s}.rate" for p in ("force_adaptive", "lstm") for s in ("hand_train", "unseen"))


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.lstm_hand_eval
    contenders = [*baselines(), Contender("lstm", {"checkpoint": LSTM_HAND_MODEL})]
    rows = evaluate(params.sim, Path(CATALOG), params.hand_demos, params.seed, cfg.trials_per_split, cfg.splits, contenders,
                    worker_count(cfg.workers), LSTM_HAND_EVAL_STAGING)  # fmt: skip
    report = summarise(rows) | {"trials_per_split": cfg.trials_per_split, "wall_time_s": wall_time_s()}
    write_report(report, LSTM_HAND_EVAL.report, LSTM_HAND_EVAL.metrics, HEADLINE)
    plot(report, LSTM_HAND_EVAL_PLOT)
    print(json.dumps(report["summary"], indent=1))


if __name__ == "__main__":
    exit_on_error(main)

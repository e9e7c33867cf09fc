"""Stage `lstm_hand_eval`: the LSTM as the hand controller in handheld mode against the force-adaptive
controller and simulated hand teleop, on the same seeded trials, on hand_train and unseen objects.

Writes reports/lstm_hand/metrics.json (success with Wilson 95% intervals, grasp force, slip, per
controller and split; per-object table), reports/lstm_hand/success.png. Figures depend on the
simulated operator model.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.eval.hand_grasp import evaluate, plot
from stages._common import out, parse, workers
from stages.lstm_hand import MODEL
from stages.objects import CATALOG

METRICS = "reports/lstm_hand/metrics.json"
PLOT = "reports/lstm_hand/success.png"


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.lstm_hand_eval
    report = evaluate(params.sim, Path(CATALOG), params.hand_demos, params.seed, cfg.trials_per_split, cfg.splits, Path(MODEL), workers(cfg.workers))
    out(METRICS).write_text(json.dumps(report, indent=2) + "\n")
    plot(report, out(PLOT))
    print(json.dumps(report["summary"], indent=1))


if __name__ == "__main__":
    main()

"""Stage `hand_vla_eval`: DexGrasp-VLA's variants (the paper's three, fine-tuned from the base, and the
from-scratch and full fine-tuning comparisons), the LSTM expert and the force-adaptive controller on
the committed plan (docs/hand_vla_eval.md): clutter grasping on hand_train and unseen objects, and
the occlusion protocol (3 s visible, 10 s black while the operator lifts, carries, rolls
and shakes the hand, then a pull on the object). The same paired trials for every policy.

Writes reports/hand_vla/ (metrics.json: success per policy and protocol; report.json: Wilson 95 %
intervals, McNemar's exact test per compared pair with Holm's correction, per-object tables, every
trial; success.png). Finished trials are kept in data/staging/hand_vla_eval: an interrupted
evaluation resumes. Every figure depends on the simulated handheld operator model.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline import paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.hand_vla import contenders, evaluate
from pipeline.eval.hand_vla_plan import plan_trials
from pipeline.parallel import worker_count
from pipeline.reports.hand_vla import headline, plot, summarise
from pipeline.sim.objects import load_catalog
from stages._common import parse


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.hand_vla_eval
    plan = plan_trials(cfg, load_catalog(paths.CATALOG), params.seed, params.hand_demos.ranges("operator"))
    trials = plan["clutter"] + plan["occlusion"]
    field = contenders(params.hand_vla.variants)
    rows = evaluate(params.sim, Path(paths.CATALOG), params.hand_demos, cfg, trials, field, worker_count(cfg.workers), paths.HAND_VLA_EVAL_STAGING)
    report = summarise(rows, learned=[c.name for c in field if not c.trigger])
    report |= {"plan": {"clutter": dict(cfg.clutter_trials), "occlusion": {cfg.occlusion_split: cfg.occlusion_trials}, "doc": "docs/hand_vla_eval.md"},
               "init": params.hand_vla.init,
               "trials": rows, "wall_time_s": wall_time_s()}  # fmt: skip
    write_report(report, paths.HAND_VLA_EVAL.report, paths.HAND_VLA_EVAL.metrics, headline(report))
    plot(report, paths.HAND_VLA_EVAL_PLOT)
    print(json.dumps({p: {c: report[p]["success"][c]["rate"] for c in report["policies"]} for p in ("clutter", "occlusion")}, indent=1))


if __name__ == "__main__":
    exit_on_error(main)

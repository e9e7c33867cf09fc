"""Stage `crosssim_eval`: hand policies in MuJoCo and in its PyBullet twin (pipeline/crosssim) on the
first trials of hand_vla_eval's clutter plan: the same seeded scenes, operators and seeds, through the
same trial code. Vision-free policies (the force-adaptive controller, the LSTM) isolate the contact
model; a VLA runs twice in PyBullet, with Bullet's renderer and with MuJoCo's drawing Bullet's state.

Writes reports/crosssim_eval/ (metrics.json: transfer ratio per policy and simulator; report.json:
success with Wilson 95 % intervals, McNemar, bootstrap intervals over objects, every run; transfer.png).
The MuJoCo runs are hand_vla_eval's rows of the same trials, but for the first `mujoco_rerun` of each
split per policy, which run here and must equal them field for field. Finished runs are kept in
data/staging/crosssim_eval: an interrupted evaluation resumes. Every figure depends on the simulated
handheld operator model.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline import paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.config import TACTILE_VARIANTS
from pipeline.errors import exit_on_error
from pipeline.eval.crosssim import SIMULATORS, reran, run_crosssim, select_trials
from pipeline.eval.hand_vla import named_contenders
from pipeline.eval.hand_vla_plan import plan_trials
from pipeline.eval.transfer import REFERENCE, reproduced, summarise, tactile_comparisons
from pipeline.parallel import worker_count
from pipeline.reports.crosssim import NOTE, difference_table, headline, plot, table
from pipeline.sim.objects import load_catalog
from stages._common import parse


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.crosssim_eval
    chosen = named_contenders(params.hand_vla.variants, cfg.policies, "params.yaml: crosssim_eval.policies")
    plan = plan_trials(params.hand_vla_eval, load_catalog(paths.CATALOG), params.seed, params.hand_demos.ranges("operator"))
    trials = select_trials(plan["clutter"], dict(cfg.clutter_trials))
    reference = json.loads(Path(paths.HAND_VLA_EVAL.report).read_text())["trials"]
    rows = run_crosssim(params.sim, Path(paths.CATALOG), params.hand_demos, params.hand_vla_eval, trials, chosen,
                        worker_count(cfg.workers), paths.CROSSSIM_EVAL_STAGING, reference, cfg.mujoco_rerun)  # fmt: skip
    summary = summarise(rows, params.seed, cfg.bootstrap)
    # does touch make a VLA more robust to the change of simulator? each tactile variant against none
    vlas = [f"vla_{v}" for v in TACTILE_VARIANTS]
    pairs = [(vlas[0], v) for v in vlas[1:]]
    differences = [d for sim in SIMULATORS if sim != REFERENCE for d in tactile_comparisons(rows, pairs, sim, params.seed, cfg.bootstrap)]
    rerun = [r for r in rows if reran(r["trial"], cfg.mujoco_rerun)]  # the MuJoCo runs made here; the others are hand_vla_eval's
    report = {
        "summary": summary, "table": table(summary), "tactile": differences, "tactile_table": difference_table(differences),
        "protocol": {"plan": "hand_vla_eval's clutter trials, the first of each split in plan order (docs/hand_vla_eval.md)",
                     "clutter_trials": dict(cfg.clutter_trials), "reference": REFERENCE,
                     "simulators": {k: v.__name__ for k, v in SIMULATORS.items()},
                     "success": "grasped, lifted >= 0.08 m and physics stable, as hand_vla_eval",
                     "transfer_ratio": "other simulator's success / MuJoCo's; percentile bootstrap over objects"},
        "mujoco_reproduces_hand_vla_eval": reproduced(rerun, reference) | {"rule": f"the first {cfg.mujoco_rerun} trials of each split per policy run in MuJoCo here; the other MuJoCo rows are hand_vla_eval's"},
        "note": NOTE, "trials": rows, "wall_time_s": wall_time_s(),
    }  # fmt: skip
    write_report(report, paths.CROSSSIM_EVAL.report, paths.CROSSSIM_EVAL.metrics, headline(summary))
    plot(summary, paths.CROSSSIM_EVAL_PLOT)
    print(report["table"])
    print(report["tactile_table"])


if __name__ == "__main__":
    exit_on_error(main)

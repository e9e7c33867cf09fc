"""Stage `pi_uni@<variant>`: one end-to-end arm-hand VLA (pipeline/policies/pi_uni.py: uni_origin, uni_enhance)
SFT from models/base_model on data/pi_uni_data (sa_demos' shared-autonomy sessions, the arm acting in
pi_uni.action_space), then chosen by rollouts, not by validation loss: each checkpoint from
pi_uni.select_from on is scored on pi_uni.select_trials closed-loop pick-and-place trials (arm_train
objects, seeds of their own, disjoint from collection and from pi_uni_eval), and the one that places most
becomes models/pi_uni/<variant>/pretrained_model.

    python -m stages.pi_uni uni_enhance

Every variant gets the same data, seed, steps, batch and selection trials. Writes models/pi_uni/<variant>/
and reports/pi_uni/train/<variant>/ (the curve, the selection's placements per checkpoint).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict

import torch

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.pi_uni import SELECT, plan_trials, select_checkpoint
from pipeline.parallel import worker_count
from pipeline.policies.pi_uni_train import train_pi_uni
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE
from pipeline.sim.objects import load_catalog
from stages._common import parse

HEADLINE = ("selection.placed_rate",)  # the rollouts decide; the validation loss: report.json


def main() -> None:
    args, params = parse(__doc__, lambda p: p.add_argument("variant", help="uni_origin | uni_enhance (pipeline/policies/pi_uni.py)"))
    cfg, out = params.pi_uni, paths.pi_uni_model(args.variant)
    torch.set_num_threads(cfg.torch_threads)
    result, candidates = train_pi_uni(params, args.variant, out)
    torch.set_num_threads(1)
    trials = plan_trials(load_catalog(paths.CATALOG), (("arm_train", cfg.select_trials),), params.seed, SELECT)
    best, placed, rows = select_checkpoint(params.sim, paths.CATALOG, candidates, trials, cfg.select_max_time_s, worker_count(cfg.workers),
                                           f"{paths.PI_UNI_EVAL_STAGING}/select_{args.variant}")  # fmt: skip
    shutil.rmtree(result.pretrained_dir)
    shutil.copytree(candidates[best], result.pretrained_dir)
    write_curve(paths.pi_uni_train_curve(args.variant), read_curve(result.out_dir / CURVE_FILE, result.steps), CURVE_COLUMNS)
    report = {
        "variant": args.variant, "action_space": cfg.action_space, "val_loss": result.val_loss, "steps": result.steps, "train_loss": result.train_loss,
        "selection": {"kept_step": best, "placed": {str(k): v for k, v in placed.items()}, "trials": len(trials),
                      "placed_rate": round(placed[best] / len(trials), 4), "rows": rows},
        "init_tensors": None if result.init is None else {"loaded": len(result.init.loaded), "new": len(result.init.new)},
        "samples_per_s": round(result.samples_per_s, 1), "data_path": result.data_path, "train_episodes": len(result.train_episodes),
        "val_episodes": result.val_episodes, "config": asdict(cfg), "wall_time_s": wall_time_s(),
    }  # fmt: skip
    reports = paths.pi_uni_train_reports(args.variant)
    write_report(report, reports.report, reports.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("variant", "val_loss", "wall_time_s")} | {"selection": {k: v for k, v in report["selection"].items() if k != "rows"}}))


if __name__ == "__main__":
    exit_on_error(main)

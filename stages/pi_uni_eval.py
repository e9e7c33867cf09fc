"""Stage `pi_uni_eval`: pi_uni's evaluation on the plan of pi_uni_eval (docs/pi_uni.md), fixed before any result.

Pick-and-place on 20 arm_train (seen) and 30 unseen objects, the same seeded scenes for every policy:
every pi_uni variant (models/pi_uni/<variant>), the privileged-state reference in pi_uni.action_space
(models/pi_uni_privileged/<space>: the floor a policy that sees must reach) and the scripted expert that
collected the demonstrations (the simulated VR operator with the DexGrasp-VLA copilot: the ceiling);
then the variants again under the camera-occlusion protocol (the scene cameras black from the grasp's
start). Writes reports/pi_uni/ (metrics.json: overall, seen, unseen and occluded success per variant with
Wilson intervals; report.json: per object, failure modes, McNemar/Holm, every trial, the replay gate of
the data; success.png). Trials come from the simulated scene and policies, the demonstrations from the
simulated VR operator model.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from pipeline import paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.pi_uni import EVAL, PRIVILEGED, occlusion_schedule, plan_trials, run_trials, summarise
from pipeline.parallel import worker_count
from pipeline.reports.pi_uni import plot
from pipeline.rollout.sa_demos import copilot_path
from pipeline.sim.objects import load_catalog
from pipeline.teleop.mapping import MappingLimits
from stages._common import parse


def main() -> None:
    _, params = parse(__doc__)
    cfg, variants = params.pi_uni_eval, params.pi_uni.variants
    workers, catalog = worker_count(cfg.workers), load_catalog(paths.CATALOG)
    gate = json.loads(Path(paths.SA_DEMOS.report).read_text())["replay_gate"]
    contenders = {v: ("lerobot", paths.pi_uni_pretrained(v)) for v in variants}
    contenders[PRIVILEGED] = ("privileged", paths.pi_uni_privileged_model(params.pi_uni.action_space))
    trials = plan_trials(catalog, cfg.trials, params.seed, EVAL)
    limits = MappingLimits.from_config(params.teleop)
    rows = run_trials(params.sim, paths.CATALOG, contenders, trials, cfg.max_time_s, workers, f"{paths.PI_UNI_EVAL_STAGING}/main", "pi_uni eval",
                      scripted=(limits, copilot_path(params)))  # fmt: skip
    occ_trials = plan_trials(catalog, cfg.occlusion_trials, params.seed, f"{EVAL}_occlusion")
    occ_rows = run_trials(params.sim, paths.CATALOG, {v: contenders[v] for v in variants}, occ_trials, cfg.max_time_s, workers,
                          f"{paths.PI_UNI_EVAL_STAGING}/occlusion", "pi_uni occlusion", occlusion=occlusion_schedule(cfg))  # fmt: skip
    pairs = [(a, b) for i, a in enumerate(variants) for b in variants[i + 1 :]]
    report = {
        "main": summarise(rows, [*pairs, *((v, PRIVILEGED) for v in variants)]), "occlusion": summarise(occ_rows, pairs),
        "replay_gate": gate, "action_space": params.pi_uni.action_space, "plan": asdict(cfg),
        "trials": rows, "occlusion_trials": occ_rows, "wall_time_s": wall_time_s(),
        "note": ("pi_uni learned from the simulated VR operator's shared-autonomy sessions (a model of a person); the scripted expert is "
                 "that operator with the DexGrasp-VLA copilot; the privileged reference reads the simulator instead of images"),
    }  # fmt: skip
    headline = [f"main.policies.{v}.{key}" for v in variants for key in ("success.rate", "splits.arm_train.rate", "splits.unseen.rate")]
    headline += [f"main.policies.{v}.success.rate" for v in (PRIVILEGED, "scripted_expert")]  # the floor and the ceiling: overall only
    headline += [f"occlusion.policies.{v}.success.rate" for v in variants]
    write_report(report, paths.PI_UNI_EVAL.report, paths.PI_UNI_EVAL.metrics, headline)
    plot(report, paths.PI_UNI_EVAL_PLOT)
    print(json.dumps({name: s["success"] for name, s in report["main"]["policies"].items()}))


if __name__ == "__main__":
    exit_on_error(main)

"""Cross-simulator evaluation -> reports/crosssim/eval.json: hand policies on the same seeded handheld trials in MuJoCo and PyBullet.

The trials are the first N objects of lstm_hand_eval's seeded plan for a split (pipeline/eval/crosssim.py);
each runs through the same rollout code (pipeline/rollout/hand_demo.py) in DexEnv and in BulletDexEnv.
Per policy: success in each simulator (Wilson 95 %), McNemar on the paired trials, the transfer ratio
(PyBullet / MuJoCo) with a bootstrap interval over objects; every trial row.

    python -m benchmarks.crosssim_eval [--policy force_adaptive --policy lstm] [--objects N] [--trials-per-object K]
                                       [--split hand_train] [--workers N] [--lstm-checkpoint PATH]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pipeline  # noqa: F401, I001  (sets MUJOCO_GL before mujoco is first imported)
from pipeline.artifacts import wall_time_s, write_json
from pipeline.crosssim.env import BulletDexEnv
from pipeline.errors import exit_on_error
from pipeline.eval.crosssim import BOOTSTRAP_SAMPLES, run_crosssim, select_trials, summarise
from pipeline.eval.hand_grasp import Contender
from pipeline.params import load_params
from pipeline.paths import CATALOG, LSTM_HAND_MODEL
from pipeline.rollout.collect import file_digest
from pipeline.sim.env import DexEnv
from pipeline.sim.objects import load_catalog

REPORT = Path("reports/crosssim/eval.json")
SIMULATORS = {"mujoco": DexEnv, "pybullet": BulletDexEnv}
POLICIES = ("force_adaptive", "lstm")  # the vision-free hand policies that exist (DexGrasp-VLA, pi_uni: later)
NOTE = ("The handheld operator is a simulated model (pipeline/operators/handheld_operator.py), the same in both simulators; "
        "every number depends on it. The policies here are vision-free (joint state, effort, tactile), so between the two "
        "runs of a trial only the physics differs: MuJoCo's soft elliptic-cone contacts vs Bullet's rigid LCP contacts "
        "(and the handheld weld built to match MuJoCo's, docs/crosssim.md).")  # fmt: skip


def contender(name: str, lstm_checkpoint: Path) -> Contender:
    if name == "force_adaptive":
        return Contender("force_adaptive", params_from_trial="controller")
    if name == "lstm":
        if not lstm_checkpoint.is_file():
            raise FileNotFoundError(f"LSTM checkpoint {lstm_checkpoint} not found: run `dvc repro lstm_hand` or pass --lstm-checkpoint")
        return Contender("lstm", {"checkpoint": str(lstm_checkpoint)})
    raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--policy", action="append", choices=POLICIES, help="repeatable (default: all)")
    ap.add_argument("--split", default="hand_train")
    ap.add_argument("--objects", type=int, default=20, help="first N objects of the split's seeded trial plan")
    ap.add_argument("--trials-per-object", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--lstm-checkpoint", type=Path, default=Path(LSTM_HAND_MODEL))
    ap.add_argument("--bootstrap", type=int, default=BOOTSTRAP_SAMPLES, help="bootstrap resamples of the objects")
    ap.add_argument("--out", type=Path, default=REPORT)
    args = ap.parse_args()
    params = load_params(args.params)
    policies = tuple(dict.fromkeys(args.policy or POLICIES))
    contenders = [contender(p, args.lstm_checkpoint) for p in policies]
    catalog = load_catalog(CATALOG)
    plan_size = params.lstm_hand_eval.trials_per_split
    trials = select_trials(params.hand_demos, catalog, params.seed, args.split, args.objects, args.trials_per_object, plan_size)
    rows = run_crosssim(params.sim, CATALOG, trials, args.split, contenders, SIMULATORS, args.workers)
    summary = summarise(rows, "mujoco", "pybullet", params.seed, args.bootstrap)
    report = {
        "summary": summary,
        "protocol": {
            "mode": "handheld", "hand": params.sim.hand, "split": args.split, "objects": args.objects,
            "trials_per_object": args.trials_per_object, "seed": params.seed,
            "trials": "lstm_hand_eval's seeded plan (pipeline/eval/hand_grasp.py plan_trials), first objects in plan order",
            "same_trials_as_lstm_hand_eval": max(trials, key=lambda s: s.index).index < plan_size,
            "held": "grasped, lifted >= 0.08 m and physics stable", "simulators": {k: v.__name__ for k, v in SIMULATORS.items()},
            "transfer_ratio": "pybullet success / mujoco success; percentile bootstrap over objects (resampled with replacement)",
        },  # fmt: skip
        "checkpoints": {c.policy: {"path": c.options["checkpoint"], "digest": file_digest(c.options["checkpoint"])}
                        for c in contenders if "checkpoint" in c.options},  # fmt: skip
        "note": NOTE, "trials": rows, "wall_time_s": wall_time_s(),
    }
    write_json(args.out, report)
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    exit_on_error(main)

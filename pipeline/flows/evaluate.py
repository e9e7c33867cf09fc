"""Flow `evaluate-hand-policies`: closed-loop trials of hand policies on the `hand_vla_eval` plan, one
Prefect task per (trial, policy), outside DVC: for a checkpoint you are iterating on, against the
stage's own contenders, on the same paired trials (docs/hand_vla_eval.md).

    python -m pipeline.flows.evaluate --policy vla_force_spatial --policy lstm --protocol occlusion --limit 40
    python -m pipeline.flows.evaluate --checkpoint mine=outputs/train/x/checkpoints/last/pretrained_model

Writes `--out` (default reports/flows/evaluate/): report.json (the stage's report layout: Wilson 95 %
intervals, McNemar per compared pair, every trial) and success.png, and a markdown table as a Prefect
artifact. Tasks run where params.yaml `parallel` points (pipeline/flows/runners.py); a task whose
worker fails is retried once. The rows equal the stage's for the same trials and contenders. Every
figure depends on the simulated handheld operator model.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from prefect import flow, task, unmapped
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE
from prefect.futures import as_completed
from tqdm import tqdm

from pipeline import paths
from pipeline.artifacts import write_json
from pipeline.config import Params
from pipeline.errors import ConfigError, exit_on_error
from pipeline.eval.hand_vla import HandContender, contenders, named_contenders, run_trial
from pipeline.eval.hand_vla_plan import PROTOCOLS, GraspTrial, plan_trials
from pipeline.flows.runners import in_worker, task_runner
from pipeline.params import load_params
from pipeline.reports.hand_vla import plot, summarise
from pipeline.sim.hand import WRIST_CAMERA
from pipeline.sim.objects import load_catalog

DEFAULT_OUT = Path("reports/flows/evaluate")


@task(name="grasp-trial", cache_policy=NO_CACHE, retries=1)
def grasp_trial(job: tuple, threads: int = 1) -> dict[str, Any]:
    """One (trial, contender) of the plan: the stage's trial function, in a worker."""
    return in_worker(run_trial, *job, threads=threads)


def select(params: Params, policies: Sequence[str], checkpoints: Mapping[str, str]) -> list[HandContender]:
    """The stage's contenders named in `policies` (all of them when empty and no checkpoint is given),
    then a VLA per `checkpoints` label -> LeRobot pretrained_model/ folder (wrist camera, language)."""
    chosen = named_contenders(params.hand_vla.variants, policies, "--policy") if policies or checkpoints else contenders(params.hand_vla.variants)
    missing = {label: path for label, path in checkpoints.items() if not Path(path, "config.json").is_file()}
    if missing:
        raise ConfigError(f"checkpoint {missing}: no LeRobot pretrained_model (config.json) there")
    extra = [HandContender("lerobot", label=label, cameras=(WRIST_CAMERA,), language=True, options={"path": path})
             for label, path in checkpoints.items()]  # fmt: skip
    names = [c.name for c in chosen + extra]
    if len(set(names)) != len(names):
        raise ConfigError(f"policy names must be unique, got {names}")
    return chosen + extra


def plan(params: Params, protocols: Sequence[str], limit: int) -> list[GraspTrial]:
    """The plan's trials of `protocols`, the first `limit` of each (0: all)."""
    bad = [p for p in protocols if p not in PROTOCOLS]
    if bad:
        raise ConfigError(f"protocol {bad}: known protocols are {list(PROTOCOLS)}")
    cfg = params.hand_vla_eval
    trials = plan_trials(cfg, load_catalog(paths.CATALOG), params.seed, params.hand_demos.ranges("operator"))
    return [t for p in protocols for t in (trials[p][:limit] if limit > 0 else trials[p])]


@flow(name="evaluate-hand-policies", log_prints=True)
def evaluate_hand_policies(
    policies: list[str] | None = None, checkpoints: dict[str, str] | None = None, protocols: list[str] | None = None,
    limit: int = 0, params_file: str = "params.yaml", out: str = str(DEFAULT_OUT), threads: int = 1,
) -> dict[str, Any]:  # fmt: skip
    """Every (trial, policy) as a task; the report as the stage writes it, in `out`."""
    params = load_params(params_file)
    field = select(params, policies or [], checkpoints or {})
    trials = plan(params, protocols or list(PROTOCOLS), limit)
    jobs = [(params.sim, str(paths.CATALOG), params.hand_demos, params.hand_vla_eval, c, t) for t in trials for c in field]
    futures = grasp_trial.map(jobs, threads=unmapped(threads))
    for _ in tqdm(as_completed(futures), total=len(futures), desc="hand policy trials", unit="trial", dynamic_ncols=True):
        pass
    rows = [f.result() for f in futures]
    report = summarise(rows, learned=[c.name for c in field if not c.trigger])
    report |= {"plan": {"protocols": protocols or list(PROTOCOLS), "limit": limit, "doc": "docs/hand_vla_eval.md"},
               "trials": rows}  # fmt: skip
    out_dir = Path(out)
    write_json(out_dir / "report.json", report)
    plot(report, out_dir / "success.png")
    table = markdown(report)
    create_markdown_artifact(table, key="hand-policy-success", description="success with Wilson 95 % intervals")
    print(table)
    return report


def markdown(report: Mapping[str, Any]) -> str:
    """Success per protocol and policy, with n and the Wilson 95 % interval."""
    lines = ["| protocol | policy | success | n | Wilson 95 % |", "|---|---|---|---|---|"]
    for protocol in PROTOCOLS:
        for policy, s in report.get(protocol, {}).get("success", {}).items():
            lines.append(f"| {protocol} | {policy} | {100 * s['rate']:.1f} % | {s['trials']} | {100 * s['ci95_low']:.1f}-{100 * s['ci95_high']:.1f} % |")
    return "\n".join(lines)


def run(policies: Sequence[str] = (), checkpoints: Mapping[str, str] | None = None, protocols: Sequence[str] = (), limit: int = 0,
        params_file: str = "params.yaml", out: str | Path = DEFAULT_OUT, workers: int | None = None) -> dict[str, Any]:  # fmt: skip
    """The flow on params' `parallel` backend with `workers` (default: hand_vla_eval.workers)."""
    params = load_params(params_file)
    runner = task_runner(params.parallel, params.hand_vla_eval.workers if workers is None else workers)
    return evaluate_hand_policies.with_options(task_runner=runner)(
        policies=list(policies), checkpoints=dict(checkpoints or {}), protocols=list(protocols), limit=limit,
        params_file=params_file, out=str(out),
    )  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", action="append", default=[], help="a hand_vla_eval contender (repeatable; default: all)")
    parser.add_argument("--checkpoint", action="append", default=[], metavar="LABEL=PATH", help="a LeRobot pretrained_model/ to evaluate too")
    parser.add_argument("--protocol", action="append", default=[], choices=PROTOCOLS, help="default: both")
    parser.add_argument("--limit", type=int, default=0, help="the first N trials of each protocol (default 0: the whole plan)")
    parser.add_argument("--workers", type=int, default=None, help="default: params hand_vla_eval.workers (0: one per core)")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    args = parser.parse_args()
    bad = [c for c in args.checkpoint if "=" not in c]
    if bad:
        raise ConfigError(f"--checkpoint {bad}: expected LABEL=PATH")
    report = run(args.policy, dict(c.split("=", 1) for c in args.checkpoint), args.protocol, args.limit, args.params, args.out, args.workers)
    print(json.dumps({p: {k: v["rate"] for k, v in report[p]["success"].items()} for p in PROTOCOLS if p in report}, indent=1))


if __name__ == "__main__":
    exit_on_error(main)

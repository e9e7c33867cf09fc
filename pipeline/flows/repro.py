"""Flow `dexcopilot-repro`: DVC stages as a Prefect run, once or on a schedule.

    python -m pipeline.flows.repro                                    # dvc repro: the whole DAG, once
    python -m pipeline.flows.repro --target hand_vla_eval             # one stage and what it needs
    python -m pipeline.flows.repro -S hand_vla_eval.workers=1         # dvc exp run with params set
    python -m pipeline.flows.repro --serve --cron "0 3 * * *"         # a deployment, run nightly

DVC decides what runs (only stages whose deps or params changed) and records it in dvc.lock or an
experiment; the flow records the run in Prefect: the command, its log tail, and the metrics that
changed against the last commit (`dvc metrics diff`) as a markdown artifact. `--serve` needs a
Prefect server (`prefect server start`, docs/scale_out.md); the ephemeral one runs no schedules.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from prefect import flow, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from pipeline.errors import ConfigError, DexcopilotError, exit_on_error

TAIL = 4000  # characters of a failed command's output kept in the error


class DvcError(DexcopilotError):
    """A dvc command failed; the message ends with its output."""


def dvc_args(targets: Sequence[str], set_params: Sequence[str]) -> list[str]:
    """`repro [targets]`, or `exp run -S k=v ... [targets]` when params are set."""
    bad = [s for s in set_params if "=" not in s]
    if bad:
        raise ConfigError(f"set_params {bad}: expected key=value (e.g. hand_vla_eval.workers=1)")
    if not set_params:
        return ["repro", *targets]
    return ["exp", "run", *(a for s in set_params for a in ("-S", s)), *targets]


@task(name="dvc", cache_policy=NO_CACHE)
def dvc(args: list[str], root: str) -> str:
    """`dvc *args` in `root`; its output, or DvcError with the output's tail."""
    done = subprocess.run([sys.executable, "-m", "dvc", *args], cwd=root, capture_output=True, text=True)  # this environment's dvc
    output = done.stdout + done.stderr
    if done.returncode != 0:
        raise DvcError(f"`dvc {' '.join(args)}` in {root} exited with {done.returncode}:\n{output[-TAIL:]}")
    print(output[-TAIL:])
    return done.stdout


@flow(name="dexcopilot-repro", log_prints=True)
def repro(targets: list[str] | None = None, set_params: list[str] | None = None, root: str = ".") -> dict[str, Any]:
    """Run the stages; return the command and the metrics that changed against HEAD."""
    args = dvc_args(targets or [], set_params or [])
    dvc(args, root)
    diff = json.loads(dvc(["metrics", "diff", "--json"], root) or "{}")
    create_markdown_artifact(markdown(diff), key="metrics-diff", description=f"dvc {' '.join(args)}: metrics changed against HEAD")
    return {"command": ["dvc", *args], "metrics_diff": diff}


def markdown(diff: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> str:
    """`dvc metrics diff --json` as a table (file, metric, HEAD, now, change)."""
    rows = [(path, key, d.get("old"), d.get("new"), d.get("diff")) for path, metrics in sorted(diff.items()) for key, d in sorted(metrics.items())]
    if not rows:
        return "No metric changed against HEAD."
    return "\n".join(["| file | metric | HEAD | now | change |", "|---|---|---|---|---|", *(f"| {' | '.join(map(str, r))} |" for r in rows)])


def deployment(name: str, cron: str, targets: Sequence[str] = (), set_params: Sequence[str] = (), root: str = ".") -> Any:
    """The flow as a deployment that runs on `cron` with these parameters."""
    return repro.to_deployment(name=name, cron=cron, parameters={"targets": list(targets), "set_params": list(set_params), "root": root})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--target", action="append", default=[], help="a stage (repeatable; default: the whole DAG)")
    parser.add_argument("-S", "--set-param", action="append", default=[], metavar="KEY=VALUE", help="run as a DVC experiment with this param")
    parser.add_argument("--root", default=".", help="the repository (default: here)")
    parser.add_argument("--serve", action="store_true", help="serve a deployment on --cron instead of running once")
    parser.add_argument("--cron", default="0 3 * * *", help='the schedule with --serve (default "0 3 * * *": 03:00 daily)')
    parser.add_argument("--name", default="dexcopilot-repro", help="the deployment's name with --serve")
    args = parser.parse_args()
    dvc_args(args.target, args.set_param)  # a malformed -S fails here, not at 03:00
    if args.serve:
        from prefect import serve

        serve(deployment(args.name, args.cron, args.target, args.set_param, args.root))
        return
    result = repro(args.target, args.set_param, args.root)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    exit_on_error(main)

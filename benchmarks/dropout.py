"""The dropout study of the hand VLA's SFT -> reports/bench/dropout.json.

Dropout (DexVLAConfig.dropout, 0.05 by default in attention, MLPs and residuals) was about a third of
every VLA training step on this CPU (docs/dag_budget.md). Whether it can go is a modelling question: this
study measured it (dropout 0 against 0.05), and the stage now takes params `hand_vla.dropout` (0). It
trains one `hand_vla` variant again exactly as the stage does (pipeline/policies/hand_vla.py: same
data, seed, steps and best-validation selection) but with `--dropout`, and measures:
- speed: `--speed-steps` SFT steps with the stage's dropout and with `--dropout`, alternating, two
  rounds, in this process (compute samples/s: the same machine spell for both);
- validation: the kept step's validation loss, beside the committed variant's;
- closed loop: hand_vla_eval's whole plan (its committed protocols and seeds), paired trial by trial
  with the committed variant's rows in reports/hand_vla/report.json, or (`--baseline retrained`) with
  the variant retrained here with the stage's dropout, evaluated in the same run: Wilson 95 %
  intervals and McNemar's exact test per protocol and split. Every closed-loop figure depends on the simulated
  handheld operator (a model of a person).

Run by hand in a full-size checkout after `dvc repro hand_vla_eval` (~20 min on this 2-core kind):

    python -m benchmarks.dropout --variant force_spatial --dropout 0.05 --baseline retrained
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.probe import machine_probe_us
from pipeline import paths
from pipeline.artifacts import json_default
from pipeline.errors import exit_on_error
from pipeline.eval.hand_vla import contenders, evaluate
from pipeline.eval.hand_vla_plan import plan_trials
from pipeline.eval.stats import paired_comparison, rate_summary
from pipeline.parallel import worker_count
from pipeline.params import load_params
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.hand_vla import train_hand_vla
from pipeline.reports.success import group
from pipeline.sim.objects import load_catalog

OUT = "reports/bench/dropout.json"
LIBRARY_DROPOUT = DexVLAConfig.__dataclass_fields__["dropout"].default  # DexVLA's own default


def alternating_speed(train_at: Callable[[float, Path], float], dropouts: tuple[float, float], steps: int, workdir: Path) -> dict[str, Any]:
    """`train_at(dropout, folder)` -> compute samples/s, run with the reference and the candidate of `dropouts`
    alternately, two rounds, in this process (the same machine spell for both): the runs and the ratio of
    their medians, candidate over reference."""
    rows = []
    for rnd in range(2):
        for p in dropouts:
            rows.append({"round": rnd, "dropout": p, "compute_samples_per_s": round(train_at(p, workdir / f"speed_{p}_{rnd}"), 1)})
    by = {p: [r["compute_samples_per_s"] for r in rows if r["dropout"] == p] for p in dropouts}
    reference, candidate = dropouts
    return {"runs": rows, "steps_per_run": steps, "ratio_of_medians": round(statistics.median(by[candidate]) / statistics.median(by[reference]), 2)}


def speed(params: Any, variant: str, dropout: float, steps: int, workdir: Path) -> dict[str, Any]:
    """`alternating_speed` of `steps` SFT steps of `variant`, the stage's dropout against `dropout`."""

    def train_at(p: float, out: Path) -> float:
        r, *_ = train_hand_vla(params, variant, out, dropout=p, steps=steps, log_every=steps, val_max_batches=1, keep="last", progress=False)
        return r.compute_samples_per_s

    return alternating_speed(train_at, (params.hand_vla.dropout, dropout), steps, workdir)


def closed_loop(params: Any, variant: str, models: dict[str, Path], workers: int, staging: Path) -> dict[str, list[dict[str, Any]]]:
    """hand_vla_eval's whole plan for each retrained checkpoint (label -> pretrained_model), in one parallel evaluation."""
    cfg = params.hand_vla_eval
    plan = plan_trials(cfg, load_catalog(paths.CATALOG), params.seed, params.hand_demos.ranges("operator"))
    committed = _committed_contender(params, variant)
    ours = [dataclasses.replace(committed, label=label, options={**committed.options, "path": path}) for label, path in models.items()]
    rows = evaluate(params.sim, Path(paths.CATALOG), params.hand_demos, cfg, plan["clutter"] + plan["occlusion"], ours, workers, staging)
    return {c.name: [r for r in rows if r["policy"] == c.name] for c in ours}


def _committed_contender(params: Any, variant: str) -> Any:
    return next(c for c in contenders(params.hand_vla.variants) if c.name == f"vla_{variant}")


def committed_rows(params: Any, variant: str) -> list[dict[str, Any]]:
    """The committed variant's trials in reports/hand_vla/report.json, the reference a retrained one is paired with."""
    name = _committed_contender(params, variant).name
    return [r for r in json.loads(Path(paths.HAND_VLA_EVAL.report).read_text())["trials"] if r["policy"] == name]


def paired(reference: list[dict[str, Any]], rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per protocol and split: both success rates (Wilson) and McNemar's exact test, trial by trial (same seeds)."""
    by_split = lambda rs: group(rs, lambda r: (r["protocol"], r["split"]))  # noqa: E731
    ref, ours = by_split(reference), by_split(rows)
    out = {}
    for protocol, split in sorted(ours):
        a, b = ({r["trial"]: bool(r["success"]) for r in rs.get((protocol, split), [])} for rs in (ref, ours))
        out[f"{protocol}/{split}"] = {"reference": rate_summary(sum(a.values()), len(a)), "retrained": rate_summary(sum(b.values()), len(b)),
                                      "mcnemar": paired_comparison(a, b)}  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--variant", default="force_spatial", help="a hand_vla variant (default force_spatial)")
    ap.add_argument("--dropout", type=float, default=LIBRARY_DROPOUT,
                    help=f"the dropout to train with instead of the stage's params hand_vla.dropout (default {LIBRARY_DROPOUT:g}, DexVLA's own)")
    ap.add_argument("--speed-steps", type=int, default=300, help="SFT steps per speed run (default 300)")
    ap.add_argument("--workers", type=int, default=0, help="evaluation workers (0: one per core)")
    ap.add_argument("--baseline", choices=("committed", "retrained"), default="committed",
                    help="what the retrained variant is paired with: the committed variant's rows in reports/hand_vla/report.json "
                         "(needs the committed upstream models), or the variant retrained here with the stage's dropout "
                         "(both from this checkout's base model: use it when the upstream was re-run on another CPU model)")  # fmt: skip
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    params = load_params(args.params)
    stage_dropout = params.hand_vla.dropout
    if args.baseline == "retrained" and args.dropout == stage_dropout:
        ap.error(f"--dropout {args.dropout:g} is the stage's own (params hand_vla.dropout): nothing to compare with --baseline retrained")
    t0, probe = time.perf_counter(), machine_probe_us()
    label = f"vla_{args.variant}_dropout_{args.dropout:g}"
    base_label = f"vla_{args.variant}_dropout_{stage_dropout:g}"
    committed = json.loads(Path(paths.hand_vla_train_reports(args.variant).report).read_text())
    validation = {"committed": {"val_loss": committed["val_loss"], "kept_step": committed["kept_step"]}}
    with tempfile.TemporaryDirectory(prefix="dexcopilot_dropout_") as tmp:
        work = Path(tmp)
        runs = {label: args.dropout} | ({base_label: stage_dropout} if args.baseline == "retrained" else {})
        models = {}
        for name, p in runs.items():
            trained, *_ = train_hand_vla(params, args.variant, work / name, dropout=p)
            kept = json.loads((trained.out_dir / "train_summary.json").read_text())["kept_step"]
            validation["retrained" if name == label else "baseline_retrained"] = {"val_loss": trained.val_loss, "kept_step": kept}
            models[name] = trained.out_dir / "pretrained_model"
        rows = closed_loop(params, args.variant, models, worker_count(args.workers), work / "staging")
        reference = rows[base_label] if args.baseline == "retrained" else committed_rows(params, args.variant)
        loop = paired(reference, rows[label])
        rates = speed(params, args.variant, args.dropout, args.speed_steps, work)
    report = {
        "variant": args.variant, "stage_dropout": stage_dropout, "dropout": args.dropout, "baseline": args.baseline,
        "validation": validation, "closed_loop": loop,
        "speed": rates,
        "note": "closed-loop success on the simulated handheld operator model, hand_vla_eval's plan and seeds; reference = "
                + ("the variant retrained here with the stage's dropout" if args.baseline == "retrained" else "the committed variant's rows")
                + "; speed alternating in one process",
        "machine": {"probe_us": probe, "probe_us_after": machine_probe_us()}, "wall_time_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2, default=json_default) + "\n")
    print(json.dumps({k: report[k] for k in ("validation", "speed")}, indent=1, default=json_default))
    return report


if __name__ == "__main__":
    exit_on_error(main)

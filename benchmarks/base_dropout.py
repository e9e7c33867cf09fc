"""The base model's dropout, measured -> reports/bench/base_dropout.json.

The base model pretrains with DexVLA's default dropout (0.05); the hand VLA and pi_uni train with
none since it cost a third of a step and bought nothing there (benchmarks/dropout.py, docs/dag_budget.md).
Whether the base can go without it as well changes every model after it, so it is measured first, here,
out of tree (nothing of the DAG's is written):
- the base pretrained as the stage does (pipeline/policies/base_model.py: same data, seed, steps) with
  `--dropout`: its validation loss, overall and per embodiment, beside the committed base's;
- one hand_vla variant (`--variant`) fine-tuned from it exactly as the stage does, its kept validation loss
  beside the committed variant's;
- closed loop: hand_vla_eval's whole plan (its committed protocols and seeds) for that variant, paired
  trial by trial with the committed variant's rows (Wilson 95 % intervals, McNemar's exact test per
  protocol and split). Every closed-loop figure depends on the simulated handheld operator (a model of a
  person). The committed rows must come from this machine kind's upstream (a CPU model with other last
  bits makes every model differ a little);
- speed: `--speed-steps` pretraining steps with the default dropout and with `--dropout`, alternating, two
  rounds, in this process (compute samples/s: the same machine spell for both).

Run by hand in a full-size checkout after `dvc repro hand_vla_eval` (~20 min on this 2-core kind):

    python -m benchmarks.base_dropout --dropout 0
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.dropout import LIBRARY_DROPOUT, alternating_speed, closed_loop, committed_rows, paired
from benchmarks.probe import machine_probe_us
from pipeline import paths
from pipeline.artifacts import json_default
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.params import load_params
from pipeline.policies.base_model import train_base_model
from pipeline.policies.hand_vla import train_hand_vla

OUT = "reports/bench/base_dropout.json"


def speed(params: Any, dropout: float, steps: int, workdir: Path) -> dict[str, Any]:
    """`alternating_speed` of `steps` pretraining steps, DexVLA's dropout against `dropout`."""

    def train_at(p: float, out: Path) -> float:
        return train_base_model(params, out, dropout=p, steps=steps, log_every=steps, val_max_batches=1, progress=False)["compute_samples_per_s"]

    return alternating_speed(train_at, (LIBRARY_DROPOUT, dropout), steps, workdir)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--dropout", type=float, default=0.0, help="the base's dropout instead of DexVLA's default (default 0)")
    ap.add_argument("--variant", default="force_spatial", help="the hand_vla variant fine-tuned from it (default force_spatial)")
    ap.add_argument("--speed-steps", type=int, default=60, help="pretraining steps per speed run (default 60)")
    ap.add_argument("--workers", type=int, default=0, help="evaluation workers (0: one per core)")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    if args.dropout == LIBRARY_DROPOUT:
        ap.error(f"--dropout {args.dropout:g} is what the stage trains with: nothing to compare")
    params = load_params(args.params)
    if params.hand_vla.variant(args.variant)[1] != "base":
        ap.error(f"variant {args.variant!r} does not start from the base model (params hand_vla)")
    t0, probe = time.perf_counter(), machine_probe_us()
    committed_base = json.loads(Path(paths.BASE_MODEL_REPORTS.report).read_text())
    committed_variant = json.loads(Path(paths.hand_vla_train_reports(args.variant).report).read_text())
    label = f"vla_{args.variant}_base_dropout_{args.dropout:g}"
    with tempfile.TemporaryDirectory(prefix="dexcopilot_base_dropout_") as tmp:
        work = Path(tmp)
        base = train_base_model(params, work / "base", dropout=args.dropout)
        trained, *_ = train_hand_vla(params, args.variant, work / args.variant, base=work / "base" / "pretrained_model")
        kept = json.loads((trained.out_dir / "train_summary.json").read_text())["kept_step"]
        rows = closed_loop(params, args.variant, {label: trained.out_dir / "pretrained_model"}, worker_count(args.workers), work / "staging")
        loop = paired(committed_rows(params, args.variant), rows[label])
        rates = speed(params, args.dropout, args.speed_steps, work)
    report = {
        "dropout": args.dropout, "stage_dropout": LIBRARY_DROPOUT, "variant": args.variant,
        "base": {"committed": {k: committed_base[k] for k in ("val_loss", "val_loss_by_embodiment", "samples_per_s")},
                 "retrained": {"val_loss": base["val_loss"], "val_loss_by_embodiment": base["val_loss_by_embodiment"],
                               "samples_per_s": round(base["samples_per_s"], 1)}},
        "variant_validation": {"committed": {"val_loss": committed_variant["val_loss"], "kept_step": committed_variant["kept_step"]},
                               "from_retrained_base": {"val_loss": trained.val_loss, "kept_step": kept}},
        "closed_loop": loop,
        "speed": rates,
        "note": "closed-loop success on the simulated handheld operator model, hand_vla_eval's plan and seeds; reference = the "
                "committed variant's rows (fine-tuned from the committed base, dropout 0.05); speed alternating in one process",
        "machine": {"probe_us": probe, "probe_us_after": machine_probe_us()}, "wall_time_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2, default=json_default) + "\n")
    print(json.dumps({k: report[k] for k in ("base", "variant_validation", "speed")}, indent=1, default=json_default))
    return report


if __name__ == "__main__":
    exit_on_error(main)

"""Stage `base_model`: DexVLA pretrained on every base_data embodiment, the project's pi0 stand-in that
every SFT starts from (docs/policy.md, "The base model").

    python -m stages.base_model

Handheld and arm-hand datasets of both hands train one policy: state and action are padded into the
shared [arm | hand] layout after each dataset's own normalisation, a camera an embodiment lacks gives
no tokens, every step is a batch of one embodiment (drawn by training frames). The camera encoders
train. Writes models/base_model/ (pretrained_model/ with the processors of the arm-hand Xhand
embodiment and embodiments.json; train_curve.csv; train_summary.json) and reports/base_model/.
"""

from __future__ import annotations

import json
from dataclasses import asdict

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.errors import exit_on_error
from pipeline.policies.base_model import train_base_model
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE
from stages._common import parse

HEADLINE = ("val_loss",)  # weighted by held-out frames; per embodiment, throughput, counts: report.json


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.base_model
    summary = train_base_model(params, paths.BASE_MODEL)
    curve = read_curve(f"{paths.BASE_MODEL}/{CURVE_FILE}", summary["steps"])
    write_curve(paths.BASE_MODEL_CURVE, curve, CURVE_COLUMNS)
    report = {k: summary[k] for k in ("steps", "batch_size", "layout_width", "train_loss", "val_loss", "val_loss_by_embodiment", "n_parameters", "embodiments")}
    report |= {"samples_per_s": round(summary["samples_per_s"], 1), "compute_samples_per_s": round(summary["compute_samples_per_s"], 1),
               "config": asdict(cfg), "wall_time_s": wall_time_s()}  # fmt: skip
    write_report(report, paths.BASE_MODEL_REPORTS.report, paths.BASE_MODEL_REPORTS.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("val_loss", "samples_per_s", "wall_time_s")}))


if __name__ == "__main__":
    exit_on_error(main)

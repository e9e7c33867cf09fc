"""Stage `hand_vla@<variant>`: one DexGrasp-VLA variant trained on data/hand_vla_features
(`none`: no tactile, the paper's pi_hand-origin; `force`: z^tac-f; `force_spatial`: z^tac-f + z^tac-s;
a `_scratch` suffix: from random weights; `_full`: full fine-tuning from the base).

    python -m stages.hand_vla force_spatial

Every variant gets the same data, seed, steps and selection rule: the weights with the best
validation loss on held-out episodes are kept, not the last ones. Images come from a frame cache
decoded once per dataset version. From the base (hand_vla.init: base), the policy shares the base's
[arm | hand] layout (the hand's dims after the arm's slots), so the state projection and the expert's
action layers carry over; on the SFT path its camera encoder is frozen and its image tokens cached. Writes models/hand_vla/<variant>/ (pretrained_model/ with its
processors; a latent-reading variant carries the tactile autoencoder) and reports/hand_vla/train/<variant>/.
"""

from __future__ import annotations

import json
from dataclasses import asdict

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.errors import exit_on_error
from pipeline.policies.hand_vla import train_hand_vla
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE
from stages._common import parse

HEADLINE = ("val_loss",)


def main() -> None:
    args, params = parse(__doc__, lambda p: p.add_argument("variant", help="none | force | force_spatial, optionally _scratch / _full"))
    cfg = params.hand_vla
    out = paths.hand_vla_model(args.variant)
    result, init, sft, layout = train_hand_vla(params, args.variant, out)
    tactile = cfg.variant(args.variant)[0]
    summary = json.loads((result.out_dir / "train_summary.json").read_text())
    curve = read_curve(result.out_dir / CURVE_FILE, result.steps)
    write_curve(paths.hand_vla_train_curve(args.variant), curve, CURVE_COLUMNS)
    report = {
        "variant": args.variant, "tactile": tactile, "init": init, "sft_path": sft, "layout": layout, "val_loss": result.val_loss,
        "init_tensors": None if result.init is None else {"loaded": len(result.init.loaded), "new": len(result.init.new)}, "kept_step": summary["kept_step"],
        "steps": result.steps, "train_loss": result.train_loss, "samples_per_s": round(result.samples_per_s, 1),
        "compute_samples_per_s": round(result.compute_samples_per_s, 1), "data_path": result.data_path,
        "train_episodes": len(result.train_episodes), "val_episodes": result.val_episodes, "config": asdict(cfg),
        "n_parameters": summary["n_parameters"], "wall_time_s": wall_time_s(),
    }  # fmt: skip
    reports = paths.hand_vla_train_reports(args.variant)
    write_report(report, reports.report, reports.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("variant", "val_loss", "kept_step", "samples_per_s", "wall_time_s")}))


if __name__ == "__main__":
    exit_on_error(main)

"""Stage `hand_vla@<variant>`: one DexGrasp-VLA variant trained on data/hand_vla_features
(`none`: no tactile, the paper's pi_hand-origin; `force`: z^tac-f; `force_spatial`: z^tac-f + z^tac-s).

    python -m stages.hand_vla force_spatial

Every variant gets the same data, seed, steps and selection rule: the weights with the best
validation loss on held-out episodes are kept, not the last ones. Images come from a frame cache
decoded once per dataset version. Writes models/hand_vla/<variant>/ (pretrained_model/ with its
processors; a latent-reading variant carries the tactile autoencoder) and reports/hand_vla/train/<variant>/.
"""

from __future__ import annotations

import json
from dataclasses import asdict

import torch

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.errors import ConfigError, exit_on_error
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE, train
from pipeline.seeding import derive_seed
from stages._common import parse

HEADLINE = ("val_loss",)


def main() -> None:
    args, params = parse(__doc__, lambda p: p.add_argument("variant", help="none | force | force_spatial"))
    cfg = params.hand_vla
    if args.variant not in cfg.variants:
        raise ConfigError(f"hand_vla: variant {args.variant!r} is not in params hand_vla.variants {list(cfg.variants)}")
    if cfg.init == "base":
        raise ConfigError("hand_vla.init: base needs the base_model stage, which this pipeline does not have yet; use scratch")
    torch.set_num_threads(cfg.torch_threads)
    policy = DexVLAConfig(
        cameras=None, tactile=args.variant,  # None: the dataset's cameras, its one wrist camera
        optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps, freeze_vision=cfg.freeze_vision, device="cpu",
    )  # fmt: skip
    out = paths.hand_vla_model(args.variant)
    result = train(
        policy, paths.HAND_VLA_FEATURES.root, out, steps=cfg.steps, batch_size=cfg.batch_size,
        seed=derive_seed(params.seed, "hand_vla"), val_episodes=cfg.val_episodes, log_every=cfg.eval_every,
        val_max_batches=None, keep="best_val", tactile_encoder=paths.TACTILE_AE_MODEL, repo_id=paths.HAND_VLA_FEATURES.repo_id,
    )  # fmt: skip
    summary = json.loads((result.out_dir / "train_summary.json").read_text())
    curve = read_curve(result.out_dir / CURVE_FILE, result.steps)
    write_curve(paths.hand_vla_train_curve(args.variant), curve, CURVE_COLUMNS)
    report = {
        "variant": args.variant, "init": cfg.init, "val_loss": result.val_loss, "kept_step": summary["kept_step"],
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

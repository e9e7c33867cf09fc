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

import torch

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.errors import ConfigError, exit_on_error
from pipeline.policies.dexvla import DexVLAConfig
from pipeline.policies.pretrain import base_layout
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE, train
from pipeline.seeding import derive_seed
from stages._common import parse

HEADLINE = ("val_loss",)


def main() -> None:
    args, params = parse(__doc__, lambda p: p.add_argument("variant", help="none | force | force_spatial, optionally _scratch / _full"))
    cfg = params.hand_vla
    if args.variant not in cfg.variants:
        raise ConfigError(f"hand_vla: variant {args.variant!r} is not in params hand_vla.variants {list(cfg.variants)}")
    tactile, init, sft = cfg.variant(args.variant)
    torch.set_num_threads(cfg.torch_threads)
    layout = base_layout(paths.BASE_MODEL_PRETRAINED) if init == "base" else {}
    policy = DexVLAConfig(
        cameras=None, tactile=tactile,  # None: the dataset's cameras, its one wrist camera
        optimizer_lr=cfg.lr, scheduler_decay_steps=cfg.steps, freeze_vision=sft, train_autocast="auto" if sft else "off",
        device="cpu", **layout,
    )  # fmt: skip
    out = paths.hand_vla_model(args.variant)
    result = train(
        policy, paths.HAND_VLA_FEATURES.root, out, steps=cfg.steps, batch_size=cfg.batch_size,
        seed=derive_seed(params.seed, "hand_vla"), val_episodes=cfg.val_episodes, log_every=cfg.eval_every,
        val_max_batches=None, keep="best_val", tactile_encoder=paths.TACTILE_AE_MODEL, repo_id=paths.HAND_VLA_FEATURES.repo_id,
        init_from=paths.BASE_MODEL_PRETRAINED if init == "base" else None,
    )  # fmt: skip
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

"""Training one pi_uni variant: SFT from the base on data/pi_uni_data, checkpoints kept every `eval_every`
steps from `select_from` on, for the closed-loop selection that picks the one pi_uni is (stages/pi_uni.py)."""

from __future__ import annotations

from pathlib import Path

from pipeline import paths
from pipeline.config import Params
from pipeline.data.read import episode_rows
from pipeline.policies.pi_uni import policy_config
from pipeline.policies.pretrain import base_layout
from pipeline.policies.train import TrainResult, train
from pipeline.seeding import derive_seed


def train_pi_uni(params: Params, variant: str, out: str | Path) -> tuple[TrainResult, dict[int, Path]]:
    """Train `variant` into `out`; returns the result and the candidate checkpoints (step -> pretrained_model)."""
    cfg, data = params.pi_uni, paths.PI_UNI_DATA
    layout = base_layout(paths.BASE_MODEL_PRETRAINED, "arm")
    n = len(episode_rows(data.root))
    result = train(
        policy_config(cfg, variant, layout), data.root, out, steps=cfg.steps, batch_size=cfg.batch_size,
        seed=derive_seed(params.seed, "pi_uni"), val_episodes=min(cfg.val_episodes, n - 1), checkpoint_every=cfg.eval_every,
        log_every=cfg.eval_every, val_max_batches=None, keep="last", init_from=paths.BASE_MODEL_PRETRAINED, repo_id=data.repo_id,
    )  # fmt: skip
    steps = sorted({*range(cfg.select_from, cfg.steps + 1, cfg.eval_every), result.steps} - {0})
    candidates = {s: Path(out) / "checkpoints" / f"{s:06d}" / "pretrained_model" for s in steps}
    return result, {s: p for s, p in candidates.items() if (p / "config.json").is_file()}

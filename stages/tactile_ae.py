"""Stage `tactile_ae`: train the fingertip tactile autoencoder on hand_demos' raw taxel maps.

Writes models/tactile_ae/encoder.pt (with its normalisation; later stages compute f^{tac-s} (5, 128)
with TactileEncoder.load(...).encode(raw)), reports/tactile_ae/metrics.json and a training curve.
"""

from __future__ import annotations

import dataclasses
import json

from pipeline.policies.hand_data import HandFrames
from pipeline.policies.tactile_ae_train import train_tactile_ae
from pipeline.seeding import derive_seed
from stages._common import load_lerobot, out, parse, write_curve
from stages.hand_demos import DATASET, REPO_ID

MODEL = "models/tactile_ae/encoder.pt"
METRICS = "reports/tactile_ae/metrics.json"
CURVE = "reports/tactile_ae/curve.csv"


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.tactile_ae
    frames = HandFrames.from_lerobot(load_lerobot(DATASET, REPO_ID), features=["tactile_raw"])
    train = dataclasses.replace(cfg.train, seed=derive_seed(params.seed, "tactile_ae"))
    result = train_tactile_ae(frames.tactile_raw, frames.episode_index, model=cfg.model, train=train)
    result.encoder.save(out(MODEL))
    write_curve(CURVE, result.curve)
    metrics = result.metrics() | {"frames": int(len(frames.episode_index)), "episodes": int(len(set(frames.episode_index.tolist())))}
    out(METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    print(json.dumps(metrics))


if __name__ == "__main__":
    main()

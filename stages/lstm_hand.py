"""Stage `lstm_hand`: behaviour-clone the vision-free LSTM hand policy on hand_demos.

Input window of x_t = [q_hand (12), tau_hand (12), fingertip forces (15)]; output the 12-DoF hand
action; MSE; train/val split by episode. Writes models/lstm_hand/policy.pt (normalisation inside),
reports/lstm_hand/train_metrics.json and a training curve.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pipeline.policies.hand_data import HandFrames
from pipeline.policies.lstm_hand_train import train_lstm_hand
from pipeline.seeding import derive_seed
from stages._common import episode_rows, load_lerobot, out, parse, write_curve
from stages.hand_demos import DATASET, REPO_ID

MODEL = "models/lstm_hand/policy.pt"
METRICS = "reports/lstm_hand/train_metrics.json"
CURVE = "reports/lstm_hand/curve.csv"


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.lstm_hand
    frames = HandFrames.from_lerobot(load_lerobot(DATASET, REPO_ID), features=["state", "effort", "tactile_force", "action"])
    rows = episode_rows(DATASET)
    keep = [r["episode_index"] for r in rows if cfg.episodes == "all" or r["success"]]
    frames = frames.select(np.isin(frames.episode_index, keep))
    train = dataclasses.replace(cfg.train, seed=derive_seed(params.seed, "lstm_hand"))
    result = train_lstm_hand(frames, model=cfg.model, train=train)
    result.policy.save(out(MODEL))
    write_curve(CURVE, result.curve)
    by_source = {s: sum(1 for r in rows if r["episode_index"] in keep and r["source"] == s) for s in ("controller", "teleop")}
    metrics = result.metrics() | {"episodes": len(keep), "episodes_by_source": by_source, "frames": int(len(frames.episode_index))}
    out(METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    print(json.dumps(metrics))


if __name__ == "__main__":
    main()

"""Stage `lstm_hand`: behaviour-clone the vision-free LSTM hand policy on hand_demos.

Input window of x_t = [q_hand, tau_hand, fingertip forces] (Xhand: 12 + 12 + 15); output the hand
action; MSE; train/val split by episode. Writes models/lstm_hand/policy.pt (normalisation inside),
reports/lstm_hand/train_metrics.json and a training curve.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pipeline.artifacts import wall_time_s, write_curve, write_report
from pipeline.data.read import episode_rows, open_dataset
from pipeline.errors import exit_on_error
from pipeline.paths import HAND_DEMOS, LSTM_HAND, LSTM_HAND_CURVE, LSTM_HAND_MODEL
from pipeline.policies.hand_data import HandDims, HandFrames
from pipeline.policies.lstm_hand_train import train_lstm_hand
from pipeline.seeding import derive_seed
from pipeline.sim.hand import hand_spec
from stages._common import parse

HEADLINE = ("val_mse", "train_seconds")


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.lstm_hand
    dims = HandDims.of(hand_spec(params.sim.hand))
    ds = open_dataset(HAND_DEMOS)
    frames = HandFrames.from_lerobot(ds, dims, features=["state", "effort", "tactile_force", "action"])
    rows = episode_rows(HAND_DEMOS.root)
    keep = [r["episode_index"] for r in rows if cfg.episodes == "all" or r["success"]]
    frames = frames.select(np.isin(frames.episode_index, keep))
    train = dataclasses.replace(cfg.train, seed=derive_seed(params.seed, "lstm_hand"))
    result = train_lstm_hand(frames, model=cfg.model, train=train)
    result.policy.save(LSTM_HAND_MODEL)
    write_curve(LSTM_HAND_CURVE, result.curve)
    by_source = {s: sum(1 for r in rows if r["episode_index"] in keep and r["source"] == s) for s in ("controller", "teleop")}
    report = result.metrics() | {"episodes": len(keep), "episodes_by_source": by_source, "frames": int(len(frames.episode_index)),
                                 "wall_time_s": wall_time_s()}  # fmt: skip
    write_report(report, LSTM_HAND.report, LSTM_HAND.metrics, HEADLINE)
    print(json.dumps(report))


if __name__ == "__main__":
    exit_on_error(main)

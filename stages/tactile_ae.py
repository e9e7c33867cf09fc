"""Stage `tactile_ae`: train the fingertip tactile autoencoder on hand_demos' raw taxel maps.

Writes models/tactile_ae/encoder.pt (with its normalisation; later stages compute f^{tac-s} (5, 128)
with TactileEncoder.load(...).encode(raw)), reports/tactile_ae/metrics.json and a training curve.
"""

from __future__ import annotations

import dataclasses
import json

from pipeline.artifacts import wall_time_s, write_curve, write_report
from pipeline.data.read import open_dataset
from pipeline.errors import exit_on_error
from pipeline.paths import HAND_DEMOS, TACTILE_AE, TACTILE_AE_CURVE, TACTILE_AE_MODEL
from pipeline.policies.hand_data import HandDims, HandFrames
from pipeline.policies.tactile_ae_train import train_tactile_ae
from pipeline.seeding import derive_seed
from pipeline.sim.hand import hand_spec
from stages._common import parse

HEADLINE = ("held_out_contact_fvu", "train_seconds")


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.tactile_ae
    dims = HandDims.of(hand_spec(params.sim.hand))
    frames = HandFrames.from_lerobot(open_dataset(HAND_DEMOS), dims, features=["tactile_raw"])
    train = dataclasses.replace(cfg.train, seed=derive_seed(params.seed, "tactile_ae"))
    result = train_tactile_ae(frames.tactile_raw, frames.episode_index, model=cfg.model, train=train)
    result.encoder.save(TACTILE_AE_MODEL)
    write_curve(TACTILE_AE_CURVE, result.curve)
    report = result.metrics() | {"frames": int(len(frames.episode_index)), "episodes": int(len(set(frames.episode_index.tolist()))),
                                 "wall_time_s": wall_time_s()}  # fmt: skip
    write_report(report, TACTILE_AE.report, TACTILE_AE.metrics, HEADLINE)
    print(json.dumps(report))


if __name__ == "__main__":
    exit_on_error(main)

"""Stage `hand_vla_features`: hand_vla_demos plus observation.tactile.latent (5, 128) from the tactile
autoencoder (models/tactile_ae/encoder.pt), as the derived LeRobot dataset data/hand_vla_features.

The latents come from the processor step a rollout runs (pipeline/policies/tactile_features.py), so a
policy trained on them reads the same bits in closed loop. The source's columns are kept as they are
and its videos hard-linked; the card records the source's sha256 and the autoencoder's. Retraining the
autoencoder re-runs this stage only: collection does not rerun.
"""

from __future__ import annotations

import json

import torch

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.paths import HAND_VLA_DEMOS, HAND_VLA_FEATURES, HAND_VLA_FEATURES_REPORTS, TACTILE_AE_MODEL
from pipeline.policies.tactile_dataset import featurise_dataset
from pipeline.sim.hand import hand_spec
from stages._common import parse

HEADLINE = ("frames_per_s",)


def main() -> None:
    _, params = parse(__doc__)
    torch.set_num_threads(1)  # the latents are the same bits at any thread count; one core is what a stage gets here
    card = {"description": __doc__.strip(), "params": {"sim": {"hand": params.sim.hand}}}
    summary = featurise_dataset(HAND_VLA_DEMOS, HAND_VLA_FEATURES, TACTILE_AE_MODEL, hand_spec(params.sim.hand).finger_names, card)
    report = {**summary, "tactile_ae_short": summary["tactile_ae"]["sha256"][:12], "torch_threads": 1, "wall_time_s": wall_time_s()}
    write_report(report, HAND_VLA_FEATURES_REPORTS.report, HAND_VLA_FEATURES_REPORTS.metrics, HEADLINE)
    print(json.dumps(report))


if __name__ == "__main__":
    exit_on_error(main)

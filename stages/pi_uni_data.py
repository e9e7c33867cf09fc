"""Stage `pi_uni_data`: the arm-hand policies' training data, data/sa_demos/shared_autonomy with its `action`
in pi_uni.action_space (the arm's six dims; the hand's joint targets as recorded) and
observation.tactile.latent (5, 128) from models/tactile_ae, as the derived LeRobot dataset data/pi_uni_data
(pipeline/policies/arm_hand_data.py). The source's other columns are kept, its videos hard-linked; the
card records the source's sha256, the action space and the autoencoder's. Changing the action space or
retraining the autoencoder re-runs this stage only: collection does not rerun.
"""

from __future__ import annotations

import json

import torch

from pipeline import paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.policies.arm_hand_data import derive_arm_hand_data
from pipeline.sim.hand import hand_spec
from stages._common import parse

HEADLINE = ("episodes",)  # frames, frames/s, the action space: report.json


def main() -> None:
    _, params = parse(__doc__)
    torch.set_num_threads(1)  # the latents are the same bits at any thread count
    space = params.pi_uni.action_space
    card = {"description": __doc__.strip(), "params": {"pi_uni": {"action_space": space}, "sim": {"hand": params.sim.hand}}}
    summary = derive_arm_hand_data(paths.sa_demos_dataset("shared"), paths.PI_UNI_DATA, space, paths.TACTILE_AE_MODEL,
                                   hand_spec(params.sim.hand).finger_names, card)  # fmt: skip
    report = {**summary, "wall_time_s": wall_time_s()}
    write_report(report, paths.PI_UNI_DATA_REPORTS.report, paths.PI_UNI_DATA_REPORTS.metrics, HEADLINE)
    print(json.dumps({k: v for k, v in report.items() if k in (*HEADLINE, "action_space", "wall_time_s")}))


if __name__ == "__main__":
    exit_on_error(main)

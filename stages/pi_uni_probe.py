"""Stage `pi_uni_probe`: can the arm-hand policy learn pick-and-place here at all? (issue 11, section 7)

DexVLA (Arm-Hand Feature Enhancement on, no tactile, the three cameras, language, state) fine-tuned
from models/base_model on the SFT path (frozen vision, cached tokens, bf16 where the CPU has it) on the
successful sessions of data/teleop_demo/shared_autonomy, then `trials` closed-loop pick-and-place
trials on arm_train objects with seeds of their own, the policy driving arm and hand. The references
on the same trials, both given privileged state instead of images: the scripted expert that made the
demonstrations, and a policy behaviour-cloned from the same sessions given the object's pose and the
target region (models/pi_uni_probe/privileged_state/). Writes models/pi_uni_probe/ and
reports/pi_uni_probe/ (metrics.json: success with its Wilson interval; report.json: training, every
trial, failure modes, the references). The demonstrations come from the simulated VR operator model.
A measurement, not a target.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict

import torch

from pipeline import paths
from pipeline.artifacts import read_curve, wall_time_s, write_curve, write_report
from pipeline.data.read import episode_rows
from pipeline.errors import DatasetError, exit_on_error
from pipeline.eval.pi_uni_probe import STATE_MODEL, evaluate_probe, plan_probe, policy_config, privileged_frames, summarise_probe
from pipeline.parallel import worker_count
from pipeline.policies.pretrain import base_layout
from pipeline.policies.state_policy import StatePolicyConfig, train_state_policy
from pipeline.policies.train import CURVE_COLUMNS, CURVE_FILE, train
from pipeline.seeding import derive_seed
from pipeline.sim.objects import load_catalog
from pipeline.teleop.mapping import MappingLimits
from stages._common import parse

HEADLINE = ("success.rate", "val_loss", "privileged_state.success.rate")


def main() -> None:
    _, params = parse(__doc__)
    cfg, data = params.pi_uni_probe, paths.teleop_demo_dataset("shared")
    torch.set_num_threads(cfg.torch_threads)
    successes = [i for i, r in enumerate(episode_rows(data.root)) if r["success"]]
    if len(successes) <= cfg.val_episodes:
        raise DatasetError(f"{data.root}: {len(successes)} successful sessions, too few to hold out pi_uni_probe.val_episodes={cfg.val_episodes}")
    t0 = time.perf_counter()
    policy = policy_config(cfg, base_layout(paths.BASE_MODEL_PRETRAINED, "arm"))
    result = train(policy, data.root, paths.PI_UNI_PROBE_MODEL, steps=cfg.steps, batch_size=cfg.batch_size, seed=derive_seed(params.seed, "pi_uni_probe"),
                   val_episodes=cfg.val_episodes, log_every=cfg.eval_every, val_max_batches=None, keep="best_val", episodes=successes,
                   init_from=paths.BASE_MODEL_PRETRAINED, repo_id=data.repo_id)  # fmt: skip
    train_s = time.perf_counter() - t0
    write_curve(paths.PI_UNI_PROBE_CURVE, read_curve(result.out_dir / CURVE_FILE, result.steps), CURVE_COLUMNS)
    frames = privileged_frames(params.sim, paths.CATALOG, data, successes)
    state_cfg = StatePolicyConfig(steps=cfg.steps, eval_every=cfg.eval_every)  # the VLA's optimiser steps, its own batch
    state = train_state_policy(frames["state"], frames["privileged"], frames["action"], frames["episode_index"], result.val_episodes,
                               state_cfg, derive_seed(params.seed, "pi_uni_probe", "state"), STATE_MODEL)  # fmt: skip
    trials = plan_probe(cfg, load_catalog(paths.CATALOG), params.seed)
    ranges = {"operator": params.teleop_demo.operator_ranges(), "controller": params.hand_demos.ranges("controller")}
    rows = evaluate_probe(params.sim, paths.CATALOG, result.pretrained_dir, cfg, trials, MappingLimits.from_config(params.teleop), ranges,
                          worker_count(cfg.workers), paths.PI_UNI_PROBE_STAGING, state_path=STATE_MODEL)  # fmt: skip
    report = summarise_probe(rows) | {
        "val_loss": result.val_loss,
        "training": {"episodes": len(successes), "train_episodes": len(result.train_episodes), "val_episodes": result.val_episodes,
                     "steps": result.steps, "wall_time_s": round(train_s, 1), "samples_per_s": round(result.samples_per_s, 1), "data_path": result.data_path,
                     "init_tensors": {"loaded": len(result.init.loaded), "new": len(result.init.new)} if result.init else None},
        "privileged_state_training": {"val_loss": state.val_loss, "steps": state.steps, "wall_time_s": round(state.train_seconds, 1),
                                      "config": asdict(state_cfg)},
        "config": asdict(cfg), "trials": rows, "wall_time_s": wall_time_s(),
        "note": ("trained on the simulated VR operator's shared-autonomy sessions (a model of a person); the references on the same "
                 "trials are that scripted expert and a policy learned from the same sessions given privileged state, not images"),
    }  # fmt: skip
    write_report(report, paths.PI_UNI_PROBE.report, paths.PI_UNI_PROBE.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("success", "val_loss", "failure_modes", "wall_time_s")}, indent=1))


if __name__ == "__main__":
    exit_on_error(main)

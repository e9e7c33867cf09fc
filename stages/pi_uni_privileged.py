"""Stage `pi_uni_privileged`: the privileged-state reference of pi_uni, one per arm action space.

An MLP from relative, current simulator state (pipeline/policies/state_policy.py) to chunks of
[arm | hand] actions, behaviour-cloned from data/sa_demos/shared_autonomy (the sessions pi_uni learns
from), once with the arm in each space of pi_uni_privileged.action_spaces (joint_abs, joint_delta,
ee_delta: pipeline/control/action_space.py), the last weights kept. Each is checked on check_trials
closed-loop pick-and-place trials on arm_train objects with seeds of their own: the action-space
comparison. Writes models/pi_uni_privileged/<space>/ and reports/pi_uni_privileged/. The demonstrations
come from the simulated VR operator model; the reference reads the simulator, never a camera.
"""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np
import torch

from pipeline import paths
from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import ConfigError, exit_on_error
from pipeline.eval.pi_uni import PRIVILEGED_CHECK, plan_trials, run_trials, summarise
from pipeline.parallel import worker_count
from pipeline.policies.arm_hand_data import action_names, arm_actions, privileged_frames
from pipeline.policies.state_policy import StatePolicyConfig, train_state_policy
from pipeline.seeding import derive_seed
from pipeline.sim.objects import load_catalog
from stages._common import parse

def main() -> None:
    _, params = parse(__doc__)
    cfg, data = params.pi_uni_privileged, paths.sa_demos_dataset("shared")
    if params.pi_uni.action_space not in cfg.action_spaces:
        raise ConfigError(f"pi_uni.action_space={params.pi_uni.action_space!r} needs its reference: add it to pi_uni_privileged.action_spaces {list(cfg.action_spaces)}")
    torch.set_num_threads(cfg.torch_threads)
    catalog = load_catalog(paths.CATALOG)
    cols = privileged_frames(data.root, catalog)
    state_cfg = StatePolicyConfig(hidden=cfg.hidden, layers=cfg.layers, chunk=cfg.chunk, n_action_steps=cfg.n_action_steps, steps=cfg.steps,
                                  batch_size=cfg.batch_size, lr=cfg.lr, torch_threads=cfg.torch_threads)  # fmt: skip
    training = {}
    for space in cfg.action_spaces:
        result = train_state_policy(cols["features"], arm_actions(space, cols), cols["episode_index"], [], space, action_names(space, data.root),
                                    state_cfg, derive_seed(params.seed, "pi_uni_privileged"), paths.pi_uni_privileged_model(space))  # fmt: skip
        training[space] = {"steps": result.steps, "train_seconds": round(result.train_seconds, 1), "final_train_loss": result.curve[-1]["train_loss"]}
    trials = plan_trials(catalog, (("arm_train", cfg.check_trials),), params.seed, PRIVILEGED_CHECK)
    contenders = {space: ("privileged", paths.pi_uni_privileged_model(space)) for space in cfg.action_spaces}
    rows = run_trials(params.sim, paths.CATALOG, contenders, trials, cfg.max_time_s, worker_count(cfg.workers), paths.PI_UNI_PRIVILEGED_STAGING,
                      "privileged-state check")  # fmt: skip
    chosen = params.pi_uni.action_space
    summary = summarise(rows, [(a, b) for a in cfg.action_spaces for b in cfg.action_spaces if a < b])
    report = {
        "action_space": chosen, "success": summary["policies"].get(chosen, {}).get("success"), "by_action_space": summary,
        "training": training, "episodes": int(len(np.unique(cols["episode_index"]))), "frames": int(len(cols["episode_index"])),
        "config": asdict(cfg), "trials": rows, "wall_time_s": wall_time_s(),
        "note": ("behaviour-cloned from the simulated VR operator's shared-autonomy sessions (a model of a person), given privileged "
                 "simulator state instead of images; checked on arm_train objects with seeds of their own"),
    }  # fmt: skip
    headline = ["success.rate"]  # in pi_uni.action_space; the comparison of spaces: report.json
    write_report(report, paths.PI_UNI_PRIVILEGED.report, paths.PI_UNI_PRIVILEGED.metrics, headline)
    print(json.dumps({k: summary["policies"][k]["success"] for k in summary["policies"]}))


if __name__ == "__main__":
    exit_on_error(main)

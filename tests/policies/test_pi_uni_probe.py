"""pi_uni_probe: its trial plan (every arm_train object, seeds of its own), one closed-loop trial in
which one LeRobot arm-hand policy drives both the arm and the hand, and the privileged-state reference
(trained on the sessions' joints plus their start scene, run without a camera)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from pipeline.config import Params, PiUniProbeConfig
from pipeline.data.lerobot_writer import EPISODES_META
from pipeline.eval.pi_uni_probe import STATE, ProbeTrial, failure_mode, plan_probe, privileged_frames, run_scripted_trial, run_trial, summarise_probe
from pipeline.paths import DatasetPaths
from pipeline.policies.state_policy import StatePolicyConfig, train_state_policy
from pipeline.policies.train import train
from pipeline.rollout.base_data import base_catalog, plan_base_data
from pipeline.rollout.pick_place import plan_pick_place
from pipeline.seeding import derive_seed
from pipeline.sim.objects import save_catalog
from pipeline.teleop.mapping import MappingLimits


def test_plan_covers_arm_train_with_seeds_disjoint_from_every_collection(catalog):
    params = Params()
    trials = plan_probe(PiUniProbeConfig(), catalog, 0)
    assert len(trials) == 40 and {t.object for t in trials} == set(catalog.names("arm_train"))
    assert plan_probe(PiUniProbeConfig(), catalog, 0) == trials and plan_probe(PiUniProbeConfig(), catalog, 1) != trials
    ours = {x for t in trials for x in (t.seed, derive_seed(t.seed, "scene"))}
    collected = {x for s in plan_pick_place(params.teleop_demo, params.hand_demos, catalog, 0) for x in (s.seed, derive_seed(s.seed, "scene"))}
    collected |= {x for specs in plan_base_data(params, base_catalog(params, catalog)).values() for s in specs for x in (s.seed, derive_seed(s.seed, "scene"))}
    assert len(ours) == 80 and not ours & collected


@pytest.mark.parametrize(("row", "mode"), [
    ({"success": True, "sim_unstable": False}, "placed"),
    ({"success": False, "sim_unstable": True}, "sim_unstable"),
    ({"success": False, "sim_unstable": False, "lifted_ever": True, "grasped_ever": True, "object_moved_m": 0.2}, "lifted, not placed"),
    ({"success": False, "sim_unstable": False, "lifted_ever": False, "grasped_ever": False, "object_moved_m": 0.05}, "pushed, never grasped"),
    ({"success": False, "sim_unstable": False, "lifted_ever": False, "grasped_ever": False, "object_moved_m": 0.0}, "never reached the object"),
])  # fmt: skip
def test_failure_modes(row, mode):
    assert failure_mode(row) == mode


def test_one_policy_drives_arm_and_hand_in_closed_loop(tiny, armhand_dataset, catalog, tmp_path):
    policy = train(tiny(tactile="none", feature_enhancement=True), armhand_dataset, tmp_path / "run", steps=1, batch_size=4, progress=False)
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    sim = replace(Params().sim, image_height=48, image_width=64)
    trial = ProbeTrial(0, catalog.names("arm_train")[0], 123)
    row = run_trial(sim, str(tmp_path / "catalog.parquet"), str(policy.pretrained_dir), 0.5, trial)
    assert row["duration_s"] == pytest.approx(0.5) and row["rejected_actions"] == 0 and not row["sim_unstable"]
    assert row["object"] == trial.object and row["success"] is False  # half a second of an untrained policy places nothing

    ranges = {"operator": Params().teleop_demo.operator_ranges(), "controller": Params().hand_demos.ranges("controller")}
    scripted = run_scripted_trial(sim, str(tmp_path / "catalog.parquet"), MappingLimits.from_config(Params().teleop), 1.0, ranges, trial)
    assert scripted["seed"] == 123 and scripted["success"] is False and failure_mode(scripted) == "never lifted"  # 1 s: still reaching


def test_the_privileged_state_reference(armhand_dataset, catalog, tmp_path):
    import json
    import shutil

    root = tmp_path / "sessions"
    shutil.copytree(armhand_dataset.root, root)
    names = catalog.names("arm_train")
    rows = [{"index": e, "seed": 1000 + e, "object_name": names[e], "success": True} for e in range(6)]
    (root / EPISODES_META).write_text("".join(json.dumps(r) + "\n" for r in rows))
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    sim = replace(Params().sim, image_height=48, image_width=64)
    frames = privileged_frames(sim, tmp_path / "catalog.parquet", DatasetPaths(str(root), "synthetic/armhand", ""), [0, 2, 3])
    n = len(frames["episode_index"])
    assert sorted(set(frames["episode_index"].tolist())) == [0, 2, 3] and frames["state"].shape == (n, 18) and frames["action"].shape == (n, 18)
    starts = {e: frames["privileged"][frames["episode_index"] == e] for e in (0, 2, 3)}
    assert all((p == p[0]).all() for p in starts.values())  # one start scene per session
    assert len({tuple(p[0][:3].round(4)) for p in starts.values()}) == 3  # each its own object pose
    assert all(p[0][-1] > 0 for p in starts.values())  # the target region's half-size

    cfg = StatePolicyConfig(hidden=16, layers=1, steps=3, batch_size=8, eval_every=3)
    model = train_state_policy(frames["state"], frames["privileged"], frames["action"], frames["episode_index"], [3], cfg, 0, tmp_path / "state", progress=False)
    trial = ProbeTrial(0, names[0], 123)
    row = run_trial(sim, str(tmp_path / "catalog.parquet"), str(model.out_dir), 0.5, trial, state=True)
    assert row["duration_s"] == pytest.approx(0.5) and not row["sim_unstable"] and row["success"] is False
    summary = summarise_probe([row | {"policy": p, "failure_mode": failure_mode(row)} for p in ("pi_uni_probe", STATE)])
    assert summary[STATE]["success"]["trials"] == 1 and "scripted_expert" not in summary

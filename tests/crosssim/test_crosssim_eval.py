"""Cross-simulator evaluation: the paired statistics on synthetic rows, the trial selection from
hand_vla_eval's plan, the rollout's simulator argument (default MuJoCo), MuJoCo's images of Bullet's
state, and real clutter trials in each simulator through the same trial code, resumed from staging."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from pipeline.config import HandDemosConfig, HandVLAEvalConfig, ObjectsConfig, SimConfig, replace
from pipeline.crosssim.env import BulletDexEnv, BulletDexEnvMuJoCoImages
from pipeline.errors import DatasetError
from pipeline.eval import hand_grasp, hand_vla
from pipeline.eval.crosssim import run_crosssim, select_trials, simulators_for
from pipeline.eval.hand_vla import HandContender
from pipeline.eval.hand_vla_plan import plan_trials
from pipeline.eval.transfer import paired_by_object, ratio_difference, reproduced, summarise, tactile_comparisons, transfer_ratio
from pipeline.reports.crosssim import difference_table, headline, table
from pipeline.rollout.hand_demo import run_hand_demo, run_handheld_grasp
from pipeline.seeding import rng
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import WRIST_CAMERA
from pipeline.sim.objects import make_catalog, save_catalog


def rows_for(policy: str, outcomes: dict[str, list[tuple[bool, bool]]]) -> list[dict]:
    rows = []
    for obj, pairs in outcomes.items():
        for k, (a, b) in enumerate(pairs):
            rows += [{"policy": policy, "simulator": "mujoco", "object": obj, "trial": k, "success": a},
                     {"policy": policy, "simulator": "pybullet", "object": obj, "trial": k, "success": b}]  # fmt: skip
    return rows


def test_summary_counts_rates_mcnemar_and_ratio():
    # 10 objects, 2 trials each: MuJoCo 16/20, PyBullet 13/20; discordant: 4 MuJoCo-only, 1 PyBullet-only
    outcomes = {f"o{i}": [(True, True), (True, True)] for i in range(5)}
    outcomes |= {"o5": [(True, False), (True, False)], "o6": [(True, False), (True, True)], "o7": [(True, False), (False, True)]}
    outcomes |= {"o8": [(False, False), (True, True)], "o9": [(False, False), (False, False)]}
    s = summarise(rows_for("p", outcomes), seed=0, samples=4000)["p"]
    mj, bt = s["success"]["mujoco"], s["success"]["pybullet"]
    assert (mj["success"], bt["success"], mj["trials"]) == (16, 13, 20)
    assert mj["ci95_low"] < 0.8 < mj["ci95_high"]
    t = s["transfer"]["pybullet"]
    assert t["mcnemar"] == {"pairs": 20, "only_mujoco": 4, "only_pybullet": 1, "p_value": pytest.approx(0.375)}
    assert t["ratio"] == 0.8125 and t["objects"] == 10 and t["undefined_resamples"] == 0
    assert t["ci_low"] < 0.8125 < t["ci_high"] <= 1.0  # no object does better in PyBullet: no resample exceeds 1
    # the bootstrap draws from the documented stream of the seed
    direct = transfer_ratio(paired_by_object(rows_for("p", outcomes), "p", "mujoco", "pybullet"), rng(0, "crosssim_eval", "bootstrap", "p", "pybullet"), 4000)
    assert {k: v for k, v in t.items() if k != "mcnemar"} == direct


def test_summary_has_a_ratio_per_other_simulator():
    rows = rows_for("v", {"a": [(True, True)], "b": [(True, False)]})
    rows += [dict(r, simulator="pybullet_mujoco_images", success=True) for r in rows if r["simulator"] == "pybullet"]
    s = summarise(rows, seed=0, samples=100)["v"]
    assert list(s["success"]) == ["mujoco", "pybullet", "pybullet_mujoco_images"]
    assert (s["transfer"]["pybullet"]["ratio"], s["transfer"]["pybullet_mujoco_images"]["ratio"]) == (0.5, 1.0)
    with pytest.raises(ValueError, match="no mujoco runs"):
        summarise([r for r in rows if r["simulator"] != "mujoco"], seed=0)


def test_ratio_difference_is_paired_over_objects():
    gen = np.random.default_rng(2)
    a = {f"o{i}": [(bool(x), bool(y))] for i, (x, y) in enumerate(gen.random((30, 2)) < [0.8, 0.4])}
    same = ratio_difference(a, a, rng(0, "d"), samples=500)
    assert (same["difference"], same["ci_low"], same["ci_high"]) == (0.0, 0.0, 0.0)  # one draw serves both ratios
    b = {k: [(x, x)] for k, [(x, _)] in a.items()}  # b transfers perfectly
    d = ratio_difference(a, b, rng(0, "d"), samples=500)
    ra = transfer_ratio(a, rng(0, "x"), 10)["ratio"]
    assert d["difference"] == pytest.approx(1.0 - ra, abs=1e-4) and d["ci_low"] > 0 and d["undefined_resamples"] == 0
    with pytest.raises(ValueError, match="different objects"):
        ratio_difference(a, {"zz": [(True, True)]}, rng(0, "d"))


def test_tactile_comparisons_and_tables():
    rows = rows_for("vla_none", {"a": [(True, False)], "b": [(True, True)]}) + rows_for("vla_force", {"a": [(True, True)], "b": [(True, True)]})
    diffs = tactile_comparisons(rows, [("vla_none", "vla_force"), ("vla_none", "vla_force_spatial")], "pybullet", 0, 200)
    assert [(d["first"], d["second"], d["difference"]) for d in diffs] == [("vla_none", "vla_force", 0.5)]  # force_spatial never ran
    assert "| vla_force - vla_none | pybullet | +0.50" in difference_table(diffs)
    s = summarise(rows, 0, 100)
    assert headline(s) == ["summary.vla_none.transfer.pybullet.ratio", "summary.vla_force.transfer.pybullet.ratio"]
    assert "| vla_none | mujoco | 100.0 % (" in table(s) and "| reference |" in table(s)


def test_bootstrap_resamples_objects_not_trials():
    # One object carries every success: a per-object bootstrap must see resamples without it.
    by_object = {"hit": [(True, True)] * 10, **{f"miss{i}": [(False, False)] * 10 for i in range(4)}}
    t = transfer_ratio(by_object, rng(0, "test"), samples=2000)
    assert t["ratio"] == 1.0 and (t["ci_low"], t["ci_high"]) == (1.0, 1.0)
    assert t["undefined_resamples"] == pytest.approx(2000 * (4 / 5) ** 5, rel=0.15)  # no "hit" drawn in 5 draws


def test_bootstrap_interval_matches_a_direct_computation():
    gen = np.random.default_rng(5)
    by_object = {f"o{i}": [(bool(a), bool(b))] for i, (a, b) in enumerate(gen.random((40, 2)) < [0.8, 0.6])}
    t = transfer_ratio(by_object, rng(3, "x"), samples=500)
    ref = np.array([v[0][0] for v in by_object.values()], float)
    oth = np.array([v[0][1] for v in by_object.values()], float)
    idx = rng(3, "x").integers(0, 40, size=(500, 40))
    expect = np.quantile(oth[idx].sum(1) / ref[idx].sum(1), [0.025, 0.975])
    assert (t["ci_low"], t["ci_high"]) == (round(float(expect[0]), 4), round(float(expect[1]), 4))
    assert t["ratio"] == round(oth.sum() / ref.sum(), 4)


def test_no_reference_success_gives_no_ratio():
    t = summarise(rows_for("p", {"a": [(False, True)], "b": [(False, False)]}), 0, 200)["p"]["transfer"]["pybullet"]
    assert t["ratio"] is None and t["ci_low"] is None and t["undefined_resamples"] == 200


def test_unpaired_or_duplicated_trials_are_errors():
    rows = rows_for("p", {"a": [(True, True)], "b": [(True, False)]})
    with pytest.raises(ValueError, match=r"not run in both mujoco and pybullet: \[\('b', 0\)\]"):
        paired_by_object(rows[:-1], "p", "mujoco", "pybullet")
    with pytest.raises(ValueError, match="appears twice in mujoco"):
        paired_by_object(rows + rows[:1], "p", "mujoco", "pybullet")
    with pytest.raises(ValueError, match="no trials"):
        paired_by_object(rows, "q", "mujoco", "pybullet")
    with pytest.raises(ValueError, match="samples >= 1"):
        transfer_ratio({"a": [(True, True)]}, rng(0), samples=0)


SIM = replace(SimConfig(), image_height=48, image_width=64)


def test_trials_are_the_first_clutter_trials_of_each_split(catalog):
    plan = plan_trials(HandVLAEvalConfig(clutter_trials=(("hand_train", 8), ("unseen", 4))), catalog, 0, HandDemosConfig().ranges("operator"))
    clutter = plan["clutter"]
    trials = select_trials(clutter, {"hand_train": 3, "unseen": 2})
    assert trials == [t for t in clutter if t.split == "hand_train"][:3] + [t for t in clutter if t.split == "unseen"][:2]
    assert len({t.target for t in trials}) == 5  # the plan cycles over each split's objects
    with pytest.raises(ValueError, match="'unseen' wants 5 trials; hand_vla_eval's plan has 4"):
        select_trials(clutter, {"unseen": 5})


def test_vision_policies_also_run_with_mujoco_images():
    vla = HandContender("lerobot", label="vla_x", cameras=(WRIST_CAMERA,))
    assert simulators_for(vla) == ("mujoco", "pybullet", "pybullet_mujoco_images")
    assert simulators_for(HandContender("force_adaptive", trigger=True)) == ("mujoco", "pybullet")
    vla_rows = rows_for("vla_x", {"a": [(True, True)]})
    vla_rows += [dict(r, simulator="pybullet_mujoco_images") for r in vla_rows if r["simulator"] == "pybullet"]
    assert headline(summarise(vla_rows, 0, 10)) == ["summary.vla_x.transfer.pybullet_mujoco_images.ratio"]  # the physics-only ratio


def test_rollout_defaults_to_mujoco():
    for fn in (run_handheld_grasp, run_hand_demo, hand_grasp.run_trial, hand_vla.run_trial):
        assert inspect.signature(fn).parameters["env_class"].default is DexEnv


def test_mujoco_draws_bullet_state(catalog):
    """BulletDexEnvMuJoCoImages' images are MuJoCo's of the same scene (Bullet's TinyRenderer's are not)."""
    sim = replace(SIM, render=True, tactile=False, cameras=(WRIST_CAMERA, "scene_left"))
    names = {"objects": catalog.names("hand_train")[:3], "hand_pose": (0.08, -0.06, 0.15, 0.0, 1.0, 0.0, 0.0)}
    images = {}
    for cls in (DexEnv, BulletDexEnvMuJoCoImages, BulletDexEnv):
        env = cls(sim, catalog, EnvOptions(mode="handheld", scene="clutter"))
        try:
            obs, _ = env.reset(seed=3, options=names)
            images[cls] = np.concatenate([obs[f"image_{WRIST_CAMERA}"], obs["image_scene_left"]], axis=1).astype(int)
        finally:
            env.close()
    mirror = np.abs(images[DexEnv] - images[BulletDexEnvMuJoCoImages]).mean()
    tiny = np.abs(images[DexEnv] - images[BulletDexEnv]).mean()
    assert mirror < 5.0 < tiny, (mirror, tiny)  # at reset only settling differs; TinyRenderer shades differently


def test_clutter_trials_in_each_simulator_resume(catalog, tmp_path):
    """The force-adaptive controller on one hand_vla_eval clutter trial in MuJoCo and PyBullet, through
    hand_vla.run_trial; a second call reads the staged runs."""
    path = tmp_path / "catalog.parquet"
    save_catalog(make_catalog(ObjectsConfig(), seed=0), path)  # the conftest catalog, as a file for the workers
    cfg, demos = HandVLAEvalConfig(clutter_trials=(("hand_train", 1),), clutter_objects=(3, 3)), HandDemosConfig()
    trials = select_trials(plan_trials(cfg, catalog, 0, demos.ranges("operator"))["clutter"], {"hand_train": 1})
    fa = HandContender("force_adaptive", trigger=True, sampled_controller=True)
    rows = run_crosssim(SimConfig(), path, demos, cfg, trials, [fa], workers=1, staging=tmp_path / "staging")
    assert [r["simulator"] for r in rows] == ["mujoco", "pybullet"] and {r["object"] for r in rows} == {trials[0].target}
    direct = hand_vla.run_trial(SimConfig(), str(path), demos, cfg, fa, trials[0])
    assert {k: v for k, v in rows[0].items() if k != "simulator"} == direct  # MuJoCo: the default path, unchanged
    for r in rows:
        assert isinstance(r["success"], bool) and not r["sim_unstable"] and r["n_objects"] == 3, r
    assert run_crosssim(SimConfig(), path, demos, cfg, trials, [fa], workers=1, staging=tmp_path / "staging") == rows
    assert summarise(rows, 0, 100)["force_adaptive"]["transfer"]["pybullet"]["mcnemar"]["pairs"] == 1
    with pytest.raises(ValueError, match="contender names must be unique"):
        run_crosssim(SimConfig(), path, demos, cfg, trials, [fa, fa], workers=1, staging=tmp_path / "other")


def test_mujoco_runs_are_read_from_hand_vla_eval_but_for_the_rerun_ones(catalog, tmp_path):
    """With hand_vla_eval's rows, only the first `rerun` trials of a split run in MuJoCo; they must equal
    their reference rows field for field, and the others are the reference's."""
    path = tmp_path / "catalog.parquet"
    save_catalog(make_catalog(ObjectsConfig(), seed=0), path)
    cfg, demos = HandVLAEvalConfig(clutter_trials=(("hand_train", 2),), clutter_objects=(3, 3)), HandDemosConfig()
    trials = select_trials(plan_trials(cfg, catalog, 0, demos.ranges("operator"))["clutter"], {"hand_train": 2})
    fa = HandContender("force_adaptive", trigger=True, sampled_controller=True)
    reference = [hand_vla.run_trial(SimConfig(), str(path), demos, cfg, fa, t) for t in trials]  # hand_vla_eval's rows
    run = lambda ref: run_crosssim(SimConfig(), path, demos, cfg, trials, [fa], 1, tmp_path / "staging", ref, rerun=1)  # noqa: E731
    rows = run(reference)
    assert [(r["simulator"], r["trial"]) for r in rows] == [("mujoco", 0), ("pybullet", 0), ("mujoco", 1), ("pybullet", 1)]
    assert [{k: v for k, v in r.items() if k != "simulator"} for r in rows if r["simulator"] == "mujoco"] == reference
    assert reproduced(rows, reference) == {"compared": 2, "identical": 2, "differ": []}
    told = [dict(reference[0]), dict(reference[1], lift_m=9.0)]
    assert run(told)[2]["lift_m"] == 9.0  # trial 1 is not re-run: read from the reference as it is
    told[0]["hold_force_n"] += 1.0
    with pytest.raises(DatasetError, match=r"1 of 1 re-run MuJoCo runs differ .*'fields': \['hold_force_n'\]"):
        run(told)


def test_lstm_runs_in_both_simulators(catalog, tmp_path):
    """The LSTM hand policy (an untrained small one, saved and loaded as the stage's is) through the same trial code."""
    from pipeline.policies.hand_data import HandDims
    from pipeline.policies.lstm_hand import LSTMHandConfig, LSTMHandPolicy, Normalization

    path = tmp_path / "catalog.parquet"
    save_catalog(make_catalog(ObjectsConfig(), seed=0), path)
    dims = HandDims(n_joints=12, n_tips=5, rows=10, cols=12)
    norm = Normalization(np.zeros(39, np.float32), np.ones(39, np.float32))
    policy = LSTMHandPolicy.create(LSTMHandConfig(window=8, hidden_size=16, head_hidden=16), dims, norm,
                                   Normalization(np.zeros(12, np.float32), np.ones(12, np.float32)), seed=0)  # fmt: skip
    checkpoint = policy.save(tmp_path / "lstm.pt")
    cfg, demos = HandVLAEvalConfig(clutter_trials=(("hand_train", 1),), clutter_objects=(2, 2)), HandDemosConfig()
    trials = select_trials(plan_trials(cfg, catalog, 0, demos.ranges("operator"))["clutter"], {"hand_train": 1})
    lstm = HandContender("lstm", options={"checkpoint": str(checkpoint)}, trigger=True)
    rows = run_crosssim(SimConfig(), path, demos, cfg, trials, [lstm], workers=1, staging=tmp_path / "staging")
    assert [(r["simulator"], r["policy"]) for r in rows] == [("mujoco", "lstm"), ("pybullet", "lstm")]
    assert all(isinstance(r["success"], bool) and np.isfinite(r["lift_m"]) for r in rows)


def test_reproduced_compares_every_field_per_trial():
    ref = [{"policy": "p", "protocol": "clutter", "split": "s", "trial": k, "success": k % 2 == 0, "lift_m": 0.1} for k in range(4)]
    rows = [dict(r, simulator="mujoco") for r in ref[:2]] + [dict(ref[2], simulator="mujoco", lift_m=0.2), dict(ref[3], simulator="mujoco", success=True),
                                                             dict(ref[0], simulator="pybullet", success=False)]  # fmt: skip
    assert reproduced(rows, ref) == {"compared": 4, "identical": 2, "differ": [{"trial": ["p", "clutter", "s", 2], "fields": ["lift_m"]},
                                                                              {"trial": ["p", "clutter", "s", 3], "fields": ["success"]}]}  # fmt: skip

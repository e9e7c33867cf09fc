"""Cross-simulator evaluation: the paired statistics on synthetic rows, the rollout's simulator argument
(default MuJoCo), and one real handheld trial in each simulator through the same rollout code."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from pipeline.config import HandDemosConfig, ObjectsConfig, SimConfig
from pipeline.crosssim.env import BulletDexEnv
from pipeline.eval.crosssim import paired_by_object, run_crosssim, select_trials, summarise, transfer_ratio
from pipeline.eval.hand_grasp import Contender, plan_trials, run_trial
from pipeline.rollout.hand_demo import run_hand_demo, run_handheld_grasp
from pipeline.seeding import rng
from pipeline.sim.env import DexEnv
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
    s = summarise(rows_for("p", outcomes), "mujoco", "pybullet", seed=0, samples=4000)["p"]
    assert (s["mujoco"]["success"], s["pybullet"]["success"], s["mujoco"]["trials"]) == (16, 13, 20)
    assert s["mujoco"]["ci95_low"] < 0.8 < s["mujoco"]["ci95_high"]
    assert s["mcnemar"] == {"pairs": 20, "only_mujoco": 4, "only_pybullet": 1, "p_value": pytest.approx(0.375)}
    t = s["transfer_ratio"]
    assert t["ratio"] == 0.8125 and t["objects"] == 10 and t["undefined_resamples"] == 0
    assert t["ci_low"] < 0.8125 < t["ci_high"] <= 1.0  # no object does better in PyBullet: no resample exceeds 1
    # reproducible from the seed, different with another
    again = summarise(rows_for("p", outcomes), "mujoco", "pybullet", seed=0, samples=4000)["p"]["transfer_ratio"]
    other = summarise(rows_for("p", outcomes), "mujoco", "pybullet", seed=1, samples=4000)["p"]["transfer_ratio"]
    assert again == t and (other["ci_low"], other["ci_high"]) != (t["ci_low"], t["ci_high"])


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
    t = summarise(rows_for("p", {"a": [(False, True)], "b": [(False, False)]}), "mujoco", "pybullet", 0, 200)["p"]["transfer_ratio"]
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


def test_trials_are_lstm_hand_eval_trials(catalog):
    cfg = HandDemosConfig()
    trials = select_trials(cfg, catalog, 0, "hand_train", 5, 1, plan_size=12)
    plan = [c for c, _ in plan_trials(cfg, catalog, 0, "hand_train", 12)]
    assert trials == plan[:5] and len({t.object for t in trials}) == 5
    two = select_trials(cfg, catalog, 0, "hand_train", 3, 2, plan_size=12)
    assert [t.object for t in two].count(trials[0].object) == 2 and len({t.object for t in two}) == 3
    with pytest.raises(ValueError, match="n_objects must be in 1..60"):
        select_trials(cfg, catalog, 0, "hand_train", 61, 1, plan_size=12)
    with pytest.raises(ValueError, match="needs two simulators"):
        run_crosssim(SimConfig(), "x", trials, "hand_train", [], {"mujoco": DexEnv}, 1)


def test_rollout_defaults_to_mujoco():
    for fn in (run_handheld_grasp, run_hand_demo, run_trial):
        assert inspect.signature(fn).parameters["env_class"].default is DexEnv


def test_one_real_trial_in_each_simulator(catalog, tmp_path):
    """The force-adaptive controller on one lstm_hand_eval trial, through run_trial, in MuJoCo and PyBullet."""
    path = tmp_path / "catalog.parquet"
    save_catalog(make_catalog(ObjectsConfig(), seed=0), path)  # the conftest catalog, as a file for the workers
    spec = select_trials(HandDemosConfig(), catalog, 0, "hand_train", 1, 1, plan_size=1)
    rows = run_crosssim(SimConfig(), str(path), spec, "hand_train", [Contender("force_adaptive", params_from_trial="controller")],
                        {"mujoco": DexEnv, "pybullet": BulletDexEnv}, workers=1)  # fmt: skip
    assert [r["simulator"] for r in rows] == ["mujoco", "pybullet"]
    assert {r["object"] for r in rows} == {spec[0].object}
    direct = run_trial(SimConfig(), str(path), Contender("force_adaptive", params_from_trial="controller"), spec[0], "hand_train")
    assert {k: v for k, v in rows[0].items() if k != "simulator"} == direct  # MuJoCo: the default path, unchanged
    for r in rows:
        assert isinstance(r["success"], bool) and not r["sim_unstable"] and r["lift_m"] > 0.01, r
    s = summarise(rows, "mujoco", "pybullet", 0, 100)["force_adaptive"]
    assert s["mcnemar"]["pairs"] == 1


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
    spec = select_trials(HandDemosConfig(), catalog, 0, "hand_train", 1, 1, plan_size=1)
    rows = run_crosssim(SimConfig(), str(path), spec, "hand_train", [Contender("lstm", {"checkpoint": str(checkpoint)})],
                        {"mujoco": DexEnv, "pybullet": BulletDexEnv}, workers=1)  # fmt: skip
    assert [(r["simulator"], r["policy"]) for r in rows] == [("mujoco", "lstm"), ("pybullet", "lstm")]
    assert all(isinstance(r["success"], bool) and np.isfinite(r["lift_m"]) for r in rows)

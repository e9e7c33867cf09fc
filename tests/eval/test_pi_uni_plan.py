"""The pi_uni_eval plan: the committed counts (4 trials per object, seen and unseen), every policy on the same
scenes, target sides balanced per object, and seeds disjoint from every collection and selection stream."""

from __future__ import annotations

from collections import Counter

import pytest

from pipeline.config import ObjectsConfig, Params
from pipeline.eval.pi_uni import EVAL, PRIVILEGED_CHECK, SELECT, compare, failure_mode, plan_trials, policy_summary
from pipeline.params import load_params
from pipeline.rollout.sa_demos import attempt_plan
from pipeline.sim.objects import Catalog, make_catalog


@pytest.fixture(scope="module")
def catalog() -> Catalog:
    return Catalog(make_catalog(ObjectsConfig(), seed=0))


def test_the_committed_plan(catalog):
    cfg = load_params().pi_uni_eval
    assert cfg.trials == (("arm_train", 80), ("unseen", 120)) and cfg.occlusion_trials == (("arm_train", 40), ("unseen", 60))
    trials = plan_trials(catalog, cfg.trials, 0, EVAL)
    assert Counter(t.split for t in trials) == {"arm_train": 80, "unseen": 120}
    per_object = Counter(t.object for t in trials)
    assert len(per_object) == 50 and set(per_object.values()) == {4}
    for obj in per_object:
        assert sorted(t.target_side for t in trials if t.object == obj) == [-1, -1, 1, 1]
    assert plan_trials(catalog, cfg.trials, 0, EVAL) == trials  # fixed by the seed: every policy meets these scenes
    assert len({t.seed for t in trials}) == 200


def test_seeds_are_disjoint_from_collection_and_selection(catalog):
    params = Params()
    evaluation = {t.seed for t in plan_trials(catalog, params.pi_uni_eval.trials, 0, EVAL)}
    occlusion = {t.seed for t in plan_trials(catalog, params.pi_uni_eval.occlusion_trials, 0, f"{EVAL}_occlusion")}
    selection = {t.seed for t in plan_trials(catalog, (("arm_train", 200),), 0, SELECT)}
    check = {t.seed for t in plan_trials(catalog, (("arm_train", 200),), 0, PRIVILEGED_CHECK)}
    collection = {s.seed for v in ("shared", "full") for s in attempt_plan(params, catalog, v).every_attempt()}
    streams = [evaluation, occlusion, selection, check, collection]
    for i, a in enumerate(streams):
        for b in streams[i + 1 :]:
            assert not a & b


def test_the_summary_pairs_trials_and_names_failures():
    rows = [{"index": i, "split": "arm_train" if i < 4 else "unseen", "object": f"o{i % 2}", "success": s, "policy": p, "sim_unstable": False,
             "lifted_ever": False, "grasped_ever": g, "object_moved_m": 0.0}
            for p, outcomes in (("a", [1, 1, 1, 0, 0, 1]), ("b", [0, 0, 1, 0, 0, 1])) for i, (s, g) in enumerate(zip(map(bool, outcomes), [1, 0] * 3))]  # fmt: skip
    rows = [r | {"failure_mode": failure_mode(r)} for r in rows]
    s = policy_summary([r for r in rows if r["policy"] == "a"])
    assert s["success"]["success"] == 4 and s["splits"]["unseen"]["trials"] == 2 and s["per_object"] == {"o0": "2/3", "o1": "2/3"}
    assert set(s["failure_modes"]) == {"placed", "never reached the object", "grasped, never lifted"}
    (test,) = compare(rows, [("a", "b")])
    assert (test["only_first"], test["only_second"], test["pairs"]) == (2, 0, 6) and test["p_holm"] == test["p_value"] == 0.5

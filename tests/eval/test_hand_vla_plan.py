"""The hand_vla_eval plan: fixed counts, every object covered, paired, and seeds disjoint from training."""

from __future__ import annotations

from collections import Counter

import pytest

from pipeline.config import HandDemosConfig, HandVLAEvalConfig, ObjectsConfig, Params, TeleopDemoConfig
from pipeline.errors import ConfigError
from pipeline.eval.hand_grasp import plan_trials as plan_lstm_trials
from pipeline.eval.hand_vla_plan import plan_split, plan_trials, trial_seeds
from pipeline.params import load_params
from pipeline.rollout.base_data import base_catalog, plan_base_data
from pipeline.rollout.hand_demo import plan_hand_demos
from pipeline.rollout.pick_place import plan_pick_place
from pipeline.seeding import derive_seed
from pipeline.sim.objects import Catalog, make_catalog

SEED = 0


@pytest.fixture(scope="module")
def catalog() -> Catalog:
    return Catalog(make_catalog(ObjectsConfig(), seed=SEED))


@pytest.fixture(scope="module")
def plan(catalog: Catalog) -> dict:
    return plan_trials(HandVLAEvalConfig(), catalog, SEED, HandDemosConfig().ranges("operator"))


def test_counts_are_the_committed_plan(plan: dict) -> None:
    """The trial counts are fixed in params.yaml before any result (docs/hand_vla_eval.md)."""
    cfg = load_params().hand_vla_eval
    assert cfg.clutter_splits == {"hand_train": 120, "unseen": 90}
    assert (cfg.occlusion_split, cfg.occlusion_trials) == ("hand_train", 180)
    assert Counter(t.split for t in plan["clutter"]) == {"hand_train": 120, "unseen": 90}
    assert len(plan["occlusion"]) == 180


def test_every_object_is_a_target_evenly(plan: dict, catalog: Catalog) -> None:
    for protocol, split, per_object in (("clutter", "hand_train", 2), ("clutter", "unseen", 3), ("occlusion", "hand_train", 3)):
        targets = Counter(t.target for t in plan[protocol] if t.split == split)
        assert set(targets) == set(catalog.names(split)), (protocol, split)
        assert set(targets.values()) == {per_object}, (protocol, split)


def test_scenes_hold_the_configured_clutter_from_one_split(plan: dict, catalog: Catalog) -> None:
    for t in plan["clutter"] + plan["occlusion"]:
        assert 3 <= len(t.objects) <= 6
        assert len(set(t.objects)) == len(t.objects)
        assert set(t.objects) <= set(catalog.names(t.split))


def test_plan_is_deterministic_and_seeded(catalog: Catalog) -> None:
    ranges = HandDemosConfig().ranges("operator")
    a = plan_split("clutter", "unseen", 10, catalog, SEED, (3, 6), ranges)
    b = plan_split("clutter", "unseen", 10, catalog, SEED, (3, 6), ranges)
    c = plan_split("clutter", "unseen", 10, catalog, SEED + 1, (3, 6), ranges)
    assert a == b
    assert [t.seed for t in a] != [t.seed for t in c]
    assert len({t.seed for t in a}) == 10


def test_eval_seeds_are_disjoint_from_every_training_and_collection_seed(plan: dict, catalog: Catalog) -> None:
    params = Params()
    training: set[int] = set()
    for spec in plan_hand_demos(params.hand_demos, catalog, SEED):
        training |= {spec.seed, derive_seed(spec.seed, "scene")}
    for spec in plan_pick_place(TeleopDemoConfig(), params.hand_demos, catalog, SEED):
        training |= {spec.seed, derive_seed(spec.seed, "scene")}
    for name in catalog.names():
        training.add(derive_seed(SEED, "grasp_check", name))
    training |= {derive_seed(SEED, stage) for stage in ("lstm_hand", "tactile_ae", "base_model", "hand_vla")}
    base = base_catalog(params, catalog)
    for specs in plan_base_data(params, base).values():  # the base model's corpus
        training |= {x for s in specs for x in (s.seed, derive_seed(s.seed, "scene"))}
    evaluation = trial_seeds(plan["clutter"]) | trial_seeds(plan["occlusion"])
    assert len(evaluation) == 2 * (210 + 180)
    assert not evaluation & training
    # the LSTM's own evaluation is an evaluation too: it may share nothing with training either
    lstm = {s.seed for split in ("hand_train", "unseen") for pair in plan_lstm_trials(params.hand_demos, catalog, SEED, split, 50) for s in pair}
    assert not lstm & training


def test_protocol_is_validated() -> None:
    with pytest.raises(ConfigError, match="load_start_s"):
        HandVLAEvalConfig(load_start_s=5.0)
    with pytest.raises(ConfigError, match="clutter_objects"):
        HandVLAEvalConfig(clutter_objects=(1, 4))

"""hand_vla_demos: the plan covers every object in rounds within the cap, an attempt records the approach
(open hand, controller) then the expert (policy) with the wrist camera, the dataset holds the
successes only and validates, and a resumed collection reuses the staged attempts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pipeline.config import HandDemosConfig, HandVLADemosConfig, HandVLAEvalConfig, LSTMHandConfig, Params, SimConfig
from pipeline.data.episodes import EpisodeStore
from pipeline.data.read import open_dataset
from pipeline.data.recording import hand_vla_demos_schema_for
from pipeline.data.schema import ACTION, HAND_SOURCE, OBS_STATE, Source, image_key
from pipeline.eval.hand_vla_plan import plan_trials, trial_seeds
from pipeline.paths import DatasetPaths
from pipeline.policies.hand_data import HandDims
from pipeline.policies.lstm_hand import LSTMHandPolicy, Normalization, input_dim
from pipeline.rollout.hand_demo import plan_hand_demos
from pipeline.rollout.attempts import PublishedAttempts
from pipeline.rollout.hand_vla_demo import PREGRASP_EVENT, attempt_plan, collect_hand_vla_demos, hand_vla_demo_episode
from pipeline.seeding import derive_seed
from pipeline.sim.hand import WRIST_CAMERA, hand_spec
from pipeline.sim.objects import save_catalog

RANGES = HandDemosConfig().ranges("operator")
XHAND = hand_spec("xhand")
WRIST = image_key(WRIST_CAMERA)


def _play(plan, outcome) -> dict[str, list[bool]]:
    """Run the rounds with `outcome(spec) -> bool` standing in for the simulator."""
    outcomes: dict[str, list[bool]] = {}
    while batch := plan.next_round(outcomes):
        for s in batch:
            outcomes.setdefault(s.target, []).append(outcome(s))
    return outcomes


def test_first_round_plans_three_successes_for_every_object(catalog):
    plan = attempt_plan(HandVLADemosConfig(), catalog, 0, RANGES)
    first = plan.next_round({})
    names = catalog.names("hand_train")
    assert plan.targets == names and len(first) == 180
    assert {t: sum(s.target == t for s in first) for t in names} == dict.fromkeys(names, 3)
    assert sorted(s.index for s in first) == list(range(180))
    for s in first:
        assert 3 <= len(s.objects) <= 6 and len(set(s.objects)) == len(s.objects) and set(s.objects) <= set(names)
    assert first == attempt_plan(HandVLADemosConfig(), catalog, 0, RANGES).next_round({})
    assert [s.seed for s in first] != [s.seed for s in attempt_plan(HandVLADemosConfig(), catalog, 1, RANGES).next_round({})]


def test_rounds_stop_at_the_successes_or_the_cap(catalog):
    cfg = HandVLADemosConfig(max_attempts_per_object=6)
    plan = attempt_plan(cfg, catalog, 0, RANGES)
    hard = set(catalog.names("hand_train")[:5])  # these never succeed
    outcomes = _play(plan, lambda s: s.target not in hard and s.seed % 3 != 0)
    assert set(outcomes) == set(plan.targets)
    for target, done in outcomes.items():
        if target in hard:
            assert done == [False] * 6  # capped
        else:  # stops at the third success, or at the cap short of it
            assert (sum(done) == 3 and done[-1] and len(done) <= 6) or (len(done) == 6 and sum(done) < 3)
    assert len({len(d) for d in outcomes.values()}) > 2  # some took 3 attempts, some more, some hit the cap
    assert plan.next_round({"x": [True] * 3} | dict.fromkeys(plan.targets, [False] * 6)) == []
    # an attempt is drawn from (seed, target, k) alone: a higher cap only adds attempts
    wider = attempt_plan(replace(cfg, max_attempts_per_object=9), catalog, 0, RANGES)
    assert all(plan.attempt(p, k) == wider.attempt(p, k) for p in range(60) for k in range(6))


def test_subset_and_bad_sizes(catalog):
    cfg = HandVLADemosConfig(n_objects=2, successes_per_object=1, max_attempts_per_object=2)
    plan = attempt_plan(cfg, catalog, 0, RANGES)
    assert len(plan.targets) == 2 and plan.targets == attempt_plan(cfg, catalog, 0, RANGES).targets
    assert [s.index for s in plan.next_round({})] == [0, 1]
    with pytest.raises(ValueError, match="n_objects is 61"):
        attempt_plan(replace(cfg, n_objects=61), catalog, 0, RANGES)
    from pipeline.errors import ConfigError

    with pytest.raises(ConfigError, match="max_attempts_per_object"):
        HandVLADemosConfig(successes_per_object=3, max_attempts_per_object=2)


def test_collection_seeds_are_disjoint_from_evaluation_seeds(catalog):
    plan = attempt_plan(HandVLADemosConfig(), catalog, 0, RANGES)
    ours = {x for s in plan.every_attempt() for x in (s.seed, derive_seed(s.seed, "scene"))}
    evaluation = {x for trials in plan_trials(HandVLAEvalConfig(), catalog, 0, RANGES).values() for x in trial_seeds(trials)}
    demos = {s.seed for s in plan_hand_demos(HandDemosConfig(), catalog, 0)}
    assert len(ours) == 2 * 600 and not ours & evaluation and not ours & demos


@pytest.fixture(scope="module")
def lstm_checkpoint(tmp_path_factory):
    """An untrained LSTM checkpoint (the wiring under test, not the grasp)."""
    dims, config = HandDims.of(XHAND), LSTMHandConfig(window=4, hidden_size=8, head_hidden=0)
    d = input_dim(dims)
    norm = Normalization(np.zeros(d, np.float32), np.ones(d, np.float32))
    acts = Normalization(np.zeros(dims.n_joints, np.float32), np.ones(dims.n_joints, np.float32))
    return LSTMHandPolicy.create(config, dims, norm, acts, seed=0).save(tmp_path_factory.mktemp("lstm") / "policy.pt")


def test_an_attempt_records_the_open_approach_then_the_expert_with_the_wrist_camera(tmp_path, catalog, lstm_checkpoint):
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    spec = attempt_plan(HandVLADemosConfig(), catalog, 0, RANGES).attempt(0, 0)
    meta, frames = hand_vla_demo_episode(SimConfig(), tmp_path / "catalog.parquet", "lstm", str(lstm_checkpoint), spec)
    frames = hand_vla_demos_schema_for(XHAND, WRIST_CAMERA, (96, 128)).check_frames(frames, "attempt")
    source = frames[HAND_SOURCE][:, 0]
    (event,) = meta.events
    n = event["frame"]
    assert event["event"] == PREGRASP_EVENT and abs(n - spec.operator.approach_s * 30) <= 1  # the operator's approach, 30 Hz
    assert (source[:n] == Source.CONTROLLER).all() and (source[n:] == Source.POLICY).all() and len(source) > n + 60
    np.testing.assert_array_equal(frames[ACTION][:n], np.broadcast_to(XHAND.open_targets(), (n, 12)).astype(np.float32))
    assert np.abs(frames[OBS_STATE][:n] - XHAND.open_targets()).max() < 0.05  # the hand stays open while approaching
    images = frames[WRIST]
    assert images.shape == (len(source), 96, 128, 3)
    assert images.reshape(len(images), -1).std(axis=1).min() > 10  # never blank
    assert np.abs(images[0].astype(int) - images[n].astype(int)).mean() > 5  # the view changes along the approach
    assert meta.task == f"grasp the {spec.target}" and meta.source == "policy" and meta.params["objects"][0] == spec.target


def test_published_attempts_are_the_successes(tmp_path, catalog):
    spec = attempt_plan(HandVLADemosConfig(), catalog, 0, RANGES).attempt(1, 0)
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    meta, frames = hand_vla_demo_episode(SimConfig(), tmp_path / "catalog.parquet", "force_adaptive", None, spec)
    store = EpisodeStore(tmp_path / "staging", hand_vla_demos_schema_for(XHAND, WRIST_CAMERA, (96, 128)))
    for index, success in ((0, True), (1, False), (2, True)):
        store.put(replace(meta, index=index, success=success), frames)
    assert PublishedAttempts(store, successful_only=True).done_indices() == [0, 2]
    assert PublishedAttempts(store, successful_only=False).done_indices() == [0, 1, 2]


def test_collection_publishes_successes_and_resumes(tmp_path, catalog):
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    cfg = HandVLADemosConfig(n_objects=2, successes_per_object=1, max_attempts_per_object=2)
    params = replace(Params(), hand_vla_demos=cfg)
    where = DatasetPaths(str(tmp_path / "hand_vla_demos"), "test/hand_vla_demos", str(tmp_path / "staging"))
    collect = lambda: collect_hand_vla_demos(params, where, {"description": "test"}, 1, expert="force_adaptive",  # noqa: E731
                                             checkpoint=None, catalog_path=tmp_path / "catalog.parquet")  # fmt: skip
    run = collect()
    wins = [r for r in run.attempts if r["success"]]
    assert run.collection["collected"] == run.collection["attempts"] == len(run.attempts) >= 2 and wins
    for target in run.targets:
        mine = [r for r in run.attempts if r["object"] == target]
        assert sum(r["success"] for r in mine) == 1 or len(mine) == 2  # its success, or the cap
    assert run.dataset["episodes"] == len(wins) and run.dataset["successes"] == len(wins)
    ds = open_dataset(where)
    assert ds.meta.total_episodes == len(wins)
    frame = ds[0]
    assert frame["task"].startswith("grasp the ") and frame[WRIST].shape == (3, 96, 128) and float(frame[WRIST].std()) > 0.02
    # interrupted: one staged attempt lost; the rerun collects it alone and reuses the rest
    staged = sorted((tmp_path / "staging").glob("episode_*.npz"))
    assert len(staged) == len(run.attempts)  # failures are staged too
    kept = {p.name: p.stat().st_mtime_ns for p in staged[1:]}
    staged[0].with_suffix(".json").unlink()
    again = collect()
    assert again.attempts == run.attempts and again.collection["collected"] == 1
    assert {p.name: p.stat().st_mtime_ns for p in sorted((tmp_path / "staging").glob("episode_*.npz"))[1:]} == kept

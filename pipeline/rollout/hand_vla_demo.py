"""The `hand_vla_demos` collection: the LSTM expert grasps in handheld clutter, approach included, with
the wrist camera and the instruction: the data DexGrasp-VLA learns from (paper: 180 successful
grasps over 60 objects).

Every episode is `run_handheld_grasp` (pipeline/rollout/hand_demo.py) in a clutter scene: the
simulated handheld operator reaches the target's pre-grasp with the hand held open (recorded,
`Source.CONTROLLER`: the VLA has no trigger and must see when to close), then the LSTM drives the
fingers (`Source.POLICY`) while the operator lifts and holds.

The plan: each target object has a seeded sequence of attempts (scene seed, clutter companions,
operator), run in rounds until it has its successes or has used the cap (pipeline/rollout/attempts.py);
the dataset holds the successful ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import HandVLADemosConfig, Params, Range, SimConfig
from pipeline.control.slots import HAND_POLICIES, make_hand_policy, policy_module
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import hand_vla_demos_schema_for
from pipeline.data.schema import Source
from pipeline.errors import DatasetError
from pipeline.operators.handheld_operator import HandheldOperatorParams
from pipeline.operators.handheld_operator import sample_params as operator_params
from pipeline.paths import DatasetPaths
from pipeline.rollout.attempts import AttemptPlan, PublishedAttempts, collect_in_rounds
from pipeline.rollout.collect import file_digest, fingerprint
from pipeline.rollout.hand_demo import Recording, grasp_task, run_handheld_grasp
from pipeline.seeding import derive_seed, rng
from pipeline.sim.hand import WRIST_CAMERA, hand_spec
from pipeline.sim.objects import Catalog, cached_catalog, load_catalog

STREAM = "hand_vla_demos"  # the seed streams of this collection (hand_vla_eval has its own)
EXPERT = "lstm"  # the expert's hand policy registry name (tests may name another, e.g. force_adaptive)
PREGRASP_EVENT = "pregrasp_reached"  # the frame the expert takes over: the first Source.POLICY frame


@dataclass(frozen=True)
class HandVLADemoSpec:
    """One attempt: a target (`objects[0]`) in its clutter, an operator and a seed."""

    index: int  # staged index: attempt * n_targets + the target's position in the plan
    target: str
    attempt: int  # 0, 1, ... for this target
    companions: tuple[str, ...]
    seed: int  # seeds the scene, the operator's tremor and the expert
    operator: HandheldOperatorParams

    @property
    def objects(self) -> tuple[str, ...]:
        return (self.target, *self.companions)


def attempt_plan(cfg: HandVLADemosConfig, catalog: Catalog, seed: int, operator_ranges: Mapping[str, Range]) -> AttemptPlan:
    """The seeded attempts of every target object (pipeline/rollout/attempts.py): attempt k of a target
    draws its clutter companions and operator from (seed, target name, k) alone."""
    names = catalog.names(cfg.split)
    if cfg.n_objects > len(names):
        raise ValueError(f"hand_vla_demos.n_objects is {cfg.n_objects}; split {cfg.split!r} has {len(names)} objects")
    if len(names) < cfg.clutter_objects[1]:
        raise ValueError(f"split {cfg.split!r} has {len(names)} objects, fewer than the {cfg.clutter_objects[1]} a scene may hold (hand_vla_demos.clutter_objects)")
    if cfg.n_objects:
        chosen = rng(seed, STREAM, "targets").permutation(len(names))[: cfg.n_objects]
        targets = [names[int(i)] for i in sorted(chosen)]
    else:
        targets = list(names)
    ranges = dict(operator_ranges)

    def attempt(position: int, k: int) -> HandVLADemoSpec:
        target = targets[position]
        r = rng(seed, STREAM, target, k)
        others = [n for n in names if n != target]
        lo, hi = cfg.clutter_objects
        picked = r.choice(len(others), size=int(r.integers(lo, hi + 1)) - 1, replace=False)
        return HandVLADemoSpec(
            index=k * len(targets) + position, target=target, attempt=k, companions=tuple(others[int(j)] for j in picked),
            seed=derive_seed(seed, STREAM, target, k), operator=operator_params(r, ranges),
        )  # fmt: skip

    return AttemptPlan(targets, cfg.successes_per_object, cfg.max_attempts_per_object, attempt)


def hand_vla_demo_episode(
    sim: SimConfig, catalog_path: str | Path, expert: str, checkpoint: str | None, spec: HandVLADemoSpec
) -> tuple[EpisodeMeta, dict]:
    """A collection worker: one attempt, recorded every tick with the wrist camera, as (EpisodeMeta, frames).
    `expert`: the hand policy's registry name; `checkpoint`: its checkpoint, if it loads one."""
    hand, dt = hand_spec(sim.hand), 1.0 / sim.control_hz
    options = {} if checkpoint is None else {"checkpoint": checkpoint}
    policy = make_hand_policy(expert, hand=hand, dt=dt, seed=spec.seed, **options)
    recording = Recording(approach=True, cameras=(WRIST_CAMERA,))
    run = run_handheld_grasp(sim, cached_catalog(catalog_path), spec.objects, spec.seed, spec.operator, policy, Source.POLICY, recording)
    meta = EpisodeMeta(
        index=spec.index, source=Source.POLICY.label, task=grasp_task(spec.target), object_name=spec.target, seed=spec.seed,
        success=run.held, signals={"lift_m": run.lift_m, "hold_force_n": run.hold_force_n, "hold_slip_mm": run.hold_slip_mm},
        params={"expert": expert, "attempt": spec.attempt, "objects": list(run.objects), "operator": spec.operator.as_dict()},
        events=[{"frame": run.approach_frames, "t_s": round(run.approach_frames * dt, 6), "event": PREGRASP_EVENT}],
        health=run.health,
    )  # fmt: skip
    return meta, run.frames


def hand_vla_demo_code(expert: str = EXPERT) -> tuple[str, ...]:
    """The modules an attempt runs (for the collection's code salt): this one, the episode, the expert."""
    return (__name__, "pipeline.rollout.hand_demo", policy_module(HAND_POLICIES, expert))


@dataclass
class VLADemoCollection:
    """What the collection produced: one row per attempt (`object`, `attempt`, `index`, `success`,
    `rejected`: "" or why it stayed out of the store, `n_objects` in the scene, the success signals
    `lift_m`, `hold_force_n`, `hold_slip_mm`), the rejected attempts' records, the targets,
    the dataset's summary and the counts (attempts, collected, reused, rejected, repaired, rounds)."""

    attempts: list[dict[str, Any]]
    rejected: list[dict]
    targets: list[str]
    dataset: dict
    collection: dict[str, int]


def _attempt_row(spec: HandVLADemoSpec, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The report's row of one attempt from its staged (or rejected) episode metadata."""
    return {
        "object": spec.target, "attempt": spec.attempt, "index": spec.index, "success": bool(meta["success"]),
        "rejected": str(meta.get("kind", "")), "n_objects": len(meta["params"]["objects"]), **meta["signals"],
    }  # fmt: skip


def collect_hand_vla_demos(
    params: Params, where: DatasetPaths, card_info: dict, workers: int, expert: str = EXPERT,
    checkpoint: str | Path | None = paths.LSTM_HAND_MODEL, catalog_path: str | Path = paths.CATALOG,
) -> VLADemoCollection:  # fmt: skip
    """The `hand_vla_demos` collection: rounds of attempts until every target has its successes or
    its cap (resuming what is staged), then the dataset of the successful attempts. The expert is
    the LSTM at `checkpoint` (`expert`, `checkpoint`: another registry policy, None if it loads none)."""
    cfg, sim = params.hand_vla_demos, params.sim
    plan = attempt_plan(cfg, load_catalog(catalog_path), params.seed, params.hand_demos.ranges("operator"))
    schema = hand_vla_demos_schema_for(hand_spec(sim.hand), WRIST_CAMERA, (sim.image_height, sim.image_width))
    store = EpisodeStore(where.staging, schema)
    checkpoint = None if checkpoint is None else str(checkpoint)
    worker = partial(hand_vla_demo_episode, sim, str(catalog_path), expert, checkpoint)
    salt = expert + code_digest(*hand_vla_demo_code(expert)) + file_digest(*([checkpoint] if checkpoint else [])) + fingerprint(sim)  # + image size, hand
    done = collect_in_rounds(plan, store, worker, workers, "hand VLA demos", salt, _attempt_row)
    rows, rejected, counts = done.rows, done.rejected, done.counts
    published = PublishedAttempts(store, successful_only=cfg.episodes == "successful")
    if not published.done_indices():
        raise DatasetError(
            f"hand_vla_demos: none of the {len(rows)} attempts succeeded, so the dataset would be empty; check the expert "
            f"{checkpoint} (reports/lstm_hand_eval) or set hand_vla_demos.episodes: all to keep failed attempts"
        )
    summary = publish_dataset(published, where, schema, int(sim.control_hz), card_info)
    return VLADemoCollection(rows, rejected, plan.targets, summary, counts)

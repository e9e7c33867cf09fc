"""The `base_data` collection: the base model's pretraining corpus, made by scripted experts in simulation.

Embodiments are `<mode>_<hand>`: `handheld_<hand>` grasps (the simulated handheld operator brings the
hand to the target, approach recorded with the wrist camera, the force-adaptive controller closes
it) and `arm_<hand>` pick-and-place (the simulated VR operator drives the UR3e through the motion
mapping and IK, the force-adaptive copilot drives the hand; the three cameras), for every hand of
`base_data.hands`. Objects are hand_train and procedurally generated shapes outside the catalog
(`objects.make_procedural`), never arm_train or unseen, so that "seen" and "unseen" keep their
meaning downstream. Instructions come from templates. Every episode is seeded by (project seed,
embodiment, k) alone; each embodiment's dataset keeps its successful episodes, provenance
`Source.CONTROLLER` (the frames' own codes say who drove each limb).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import Params, SimConfig, TeleopDemoConfig
from pipeline.control.force_adaptive import ForceAdaptiveParams
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.slots import make_hand_policy
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import arm_hand_schema_for, hand_vla_demos_schema_for
from pipeline.data.schema import DatasetSchema, Source
from pipeline.errors import DatasetError
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.handheld_operator import HandheldOperatorParams
from pipeline.operators.handheld_operator import sample_params as handheld_params
from pipeline.operators.vr_operator import VROperatorParams
from pipeline.operators.vr_operator import sample_params as vr_params
from pipeline.parallel import map_ordered
from pipeline.paths import base_embodiment as embodiment
from pipeline.rollout.collect import collect, fingerprint
from pipeline.rollout.hand_demo import Recording, run_handheld_grasp
from pipeline.rollout.attempts import PublishedAttempts
from pipeline.rollout.pick_place import PickPlaceSpec, run_pick_place
from pipeline.seeding import derive_seed, rng
from pipeline.sim.hand import WRIST_CAMERA, hand_spec
from pipeline.sim.objects import Catalog, cached_catalog, load_catalog, make_procedural, save_catalog, spoken_name
from pipeline.teleop.mapping import MappingLimits

STREAM = "base_data"  # the seed streams of this collection
MODES = ("handheld", "arm")
EXPERT = "force_adaptive"
TEMPLATES = {
    "handheld": ("grasp the {}", "pick up the {}", "take the {}", "lift the {}", "hold the {}"),
    "arm": ("pick up the {} and place it in the target region", "put the {} in the target region",
            "move the {} to the target region", "place the {} on the target"),
}  # fmt: skip


@dataclass(frozen=True)
class BaseEpisodeSpec:
    """One episode of the corpus: an embodiment, a target (`objects[0]`) among others, its instruction and experts."""

    index: int
    mode: str  # handheld | arm
    hand: str
    objects: tuple[str, ...]
    placement: str
    task: str
    seed: int
    operator: HandheldOperatorParams | VROperatorParams
    controller: ForceAdaptiveParams


def base_catalog(params: Params, catalog: Catalog) -> Catalog:
    """hand_train and the corpus's procedural shapes, as the catalog its episodes load."""
    shapes = make_procedural(params.objects, params.base_data.procedural_objects, params.seed)
    return Catalog(pd.concat([catalog.split("hand_train").df, shapes], ignore_index=True), paths.BASE_OBJECTS)


def plan_base_data(params: Params, catalog: Catalog) -> dict[str, list[BaseEpisodeSpec]]:
    """Every embodiment's episodes, deterministic from the project seed: {embodiment: specs}."""
    cfg = params.base_data
    train, shapes = catalog.split("hand_train").names(), catalog.split("procedural").names()
    every = train + shapes
    plan: dict[str, list[BaseEpisodeSpec]] = {}
    for hand, n_handheld, n_arm in zip(cfg.hands, cfg.handheld_episodes, cfg.arm_episodes, strict=True):
        for mode, n in (("handheld", n_handheld), ("arm", n_arm)):
            specs = []
            for k in range(n):
                r = rng(params.seed, STREAM, mode, hand, k)
                pool = shapes if shapes and r.random() < cfg.procedural_fraction else train
                target = pool[int(r.integers(len(pool)))]
                lo, hi = cfg.clutter_objects if mode == "handheld" else (2, 4)  # pick_place holds 1..4 objects
                others = [o for o in every if o != target]
                n_others = int(r.integers(lo, hi + 1)) - 1 if r.random() < cfg.clutter_fraction else 0
                companions = tuple(others[int(j)] for j in r.choice(len(others), size=n_others, replace=False))
                templates = TEMPLATES[mode]
                task = templates[int(r.integers(len(templates)))].format(spoken_name(catalog.row(target)))
                operator = (handheld_params(r, params.hand_demos.ranges("operator")) if mode == "handheld"
                            else vr_params(r, params.teleop_demo.operator_ranges()))  # fmt: skip
                specs.append(BaseEpisodeSpec(
                    index=k, mode=mode, hand=hand, objects=(target, *companions), placement=cfg.placements[k % len(cfg.placements)],
                    task=task, seed=derive_seed(params.seed, STREAM, mode, hand, k), operator=operator,
                    controller=controller_params(r, params.hand_demos.ranges("controller")),
                ))  # fmt: skip
            if specs:
                plan[embodiment(mode, hand)] = specs
    return plan


def schema_of(sim: SimConfig, mode: str, hand: str) -> DatasetSchema:
    """handheld: the hand_vla_demos schema (wrist camera); arm: the arm_hand schema (every camera)."""
    spec, hw = hand_spec(hand), (sim.image_height, sim.image_width)
    return hand_vla_demos_schema_for(spec, WRIST_CAMERA, hw) if mode == "handheld" else arm_hand_schema_for(spec, sim.cameras, hw)


def base_episode(
    sim: SimConfig, catalog_path: str | Path, limits: MappingLimits, arm_max_time_s: float, spec: BaseEpisodeSpec
) -> tuple[EpisodeMeta, dict]:
    """A collection worker: one episode as (EpisodeMeta, frames)."""
    sim = replace(sim, hand=spec.hand)
    catalog = cached_catalog(catalog_path)
    if spec.mode == "handheld":
        hand = hand_spec(spec.hand)
        policy = make_hand_policy(EXPERT, hand=hand, dt=1.0 / sim.control_hz, seed=spec.seed, params=spec.controller)
        recording = Recording(approach=True, cameras=(WRIST_CAMERA,))
        run = run_handheld_grasp(sim, catalog, spec.objects, spec.seed, spec.operator, policy, Source.CONTROLLER, recording)
        success, frames, health = run.held, run.frames, run.health
        signals: dict[str, Any] = {"lift_m": run.lift_m, "hold_force_n": run.hold_force_n, "hold_slip_mm": run.hold_slip_mm}
        placed, events = list(run.objects), []
    else:
        session = PickPlaceSpec(spec.index, "shared", spec.objects[0], 0, spec.seed, spec.operator, spec.controller,
                                HandTeleopParams(), TeleopDemoConfig().log_epoch)  # fmt: skip
        result = run_pick_place(sim, catalog, session, limits, arm_max_time_s, render=True, placement=spec.placement,
                                companions=spec.objects[1:])  # fmt: skip
        m = result.meta
        success, frames, health, signals = m["success"], result.frames, m["health"], m["signals"]
        placed, events = list(spec.objects), m["events"]
    meta = EpisodeMeta(
        index=spec.index, source=Source.CONTROLLER.label, task=spec.task, object_name=spec.objects[0], seed=spec.seed,
        success=bool(success), signals=signals, events=events, health=health,
        params={"mode": spec.mode, "hand": spec.hand, "placement": spec.placement, "objects": placed,
                "operator": spec.operator.as_dict(), "controller": spec.controller.as_dict()},
    )  # fmt: skip
    return meta, frames


def base_data_code() -> tuple[str, ...]:
    """The modules an episode runs (for the collection's code salt)."""
    return (__name__, "pipeline.rollout.hand_demo", "pipeline.rollout.pick_place", "pipeline.control.force_adaptive")


@dataclass
class BaseDataRun:
    """Per embodiment: every episode's row (index, object, procedural, n_objects, placement, success,
    rejected), the dataset summary, and the collection counts."""

    episodes: dict[str, list[dict[str, Any]]]
    datasets: dict[str, dict]
    collection: dict[str, dict[str, int]]
    rejected: dict[str, list[dict]]


def collect_base_data(params: Params, card_info: dict, workers: int, catalog_path: str | Path = paths.CATALOG) -> BaseDataRun:
    """Write the corpus's catalog, collect every embodiment (resuming what is staged), then publish each
    one's successful episodes, the datasets written side by side (one per core, as teleop_demo's): a
    writer keeps ~1.6 cores busy, and arm_xhand's three cameras take as long as the rest together."""
    catalog = base_catalog(params, load_catalog(catalog_path))
    save_catalog(catalog.df, paths.BASE_OBJECTS)
    plan = plan_base_data(params, catalog)
    worker = partial(base_episode, params.sim, paths.BASE_OBJECTS, MappingLimits.from_config(params.teleop), params.base_data.arm_max_time_s)
    salt = code_digest(*base_data_code()) + fingerprint(params.sim) + fingerprint(catalog.df.to_dict("list"))
    successful_only = params.base_data.episodes == "successful"
    run = BaseDataRun({}, {}, {}, {})
    jobs: list[tuple[str, DatasetSchema, int, dict, bool]] = []
    for name, specs in plan.items():
        mode, hand = specs[0].mode, specs[0].hand
        schema = schema_of(params.sim, mode, hand)
        store = EpisodeStore(paths.base_data_dataset(name).staging, schema)
        run.collection[name] = collect(store, specs, worker, workers, f"base data ({name})", salt)
        rejected = store.rejected()
        run.rejected[name] = list(rejected.values())
        run.episodes[name] = [_row(catalog, s, store.meta(s.index).to_json() if s.index in store else rejected[s.index]) for s in specs]
        if not PublishedAttempts(store, successful_only).done_indices():
            raise DatasetError(f"base_data: no {name} episode of {len(specs)} succeeded; check the force-adaptive controller and hand {hand!r}, "
                               "or set base_data.episodes: all to keep failed episodes")  # fmt: skip
        jobs.append((name, schema, int(params.sim.control_hz), card_info | {"embodiment": name, "mode": mode, "hand": hand}, successful_only))
    for (name, *_), summary in zip(jobs, map_ordered(_publish, jobs, workers, desc="publishing", unit="dataset"), strict=True):
        run.datasets[name] = summary
    return run


def _publish(job: tuple[str, DatasetSchema, int, dict, bool]) -> dict[str, Any]:
    """Write and validate one embodiment's dataset from its staged episodes (a pool worker's job)."""
    name, schema, fps, info, successful_only = job
    where = paths.base_data_dataset(name)
    return publish_dataset(PublishedAttempts(EpisodeStore(where.staging, schema), successful_only), where, schema, fps, info, progress=False)


def _row(catalog: Catalog, spec: BaseEpisodeSpec, meta: dict[str, Any]) -> dict[str, Any]:
    return {
        "index": spec.index, "object": spec.objects[0], "procedural": catalog.row(spec.objects[0])["split"] == "procedural",
        "n_objects": len(spec.objects), "placement": spec.placement if spec.mode == "arm" else "", "task": spec.task,
        "success": bool(meta["success"]), "rejected": str(meta.get("kind", "")),
    }  # fmt: skip

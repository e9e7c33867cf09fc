"""The `teleop_demo` collection: every session of both variants, staged resumably, published as one
LeRobot dataset per variant with its MCAP logs beside it, each log checked to convert back exactly.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import Params
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.mcap_convert import check_roundtrip
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import arm_hand_schema_for
from pipeline.data.schema import DatasetSchema
from pipeline.parallel import map_ordered
from pipeline.rollout.collect import collect
from pipeline.rollout.pick_place import VARIANT_LABELS, pick_place_code, pick_place_episode, plan_pick_place
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import load_catalog
from pipeline.teleop.mapping import MappingLimits

DESCRIPTION = (
    "The simulated VR operator picks and places every arm_train object in arm mode, `repeats` times, with "
    "shared autonomy (the force-adaptive controller as hand copilot) and with full teleoperation (the "
    "operator also drives the fingers), every session recorded to MCAP."
)


@dataclass
class TeleopDemoRun:
    """What a collection produced, per variant: the staged episodes' metadata and the checks."""

    metas: dict[str, list[EpisodeMeta]] = field(default_factory=dict)
    rejected: dict[str, list[dict]] = field(default_factory=dict)  # unstable / invalid sessions: failures
    collection: dict[str, dict[str, int]] = field(default_factory=dict)
    mcap_roundtrip: dict[str, dict[str, Any]] = field(default_factory=dict)
    log_bytes: int = 0


def schema_of(params: Params) -> DatasetSchema:
    sim = params.sim
    cameras = sim.cameras if params.teleop_demo.render else ()
    return arm_hand_schema_for(hand_spec(sim.hand), cameras, (sim.image_height, sim.image_width))


def _log(index: int) -> Path:
    return Path(paths.TELEOP_DEMO_STAGING) / "logs" / f"session_{index:06d}.mcap"


def _publish(job: tuple[str, DatasetSchema, int, dict]) -> dict[str, Any]:
    """Write and validate one variant's LeRobot dataset, then check its logs convert back exactly."""
    variant, schema, fps, card = job
    where = paths.teleop_demo_dataset(variant)
    store = EpisodeStore(where.staging, schema)
    info = {"description": DESCRIPTION, "variant": VARIANT_LABELS[variant], "params": card,
            "note": "the operator is a simulated VR operator model (pipeline/operators/vr_operator.py), not a person"}  # fmt: skip
    publish_dataset(store, where, schema, fps, info, progress=False)
    return check_roundtrip(store, _log, schema, fps)


def collect_teleop_demo(params: Params, workers: int) -> TeleopDemoRun:
    """Collect (resuming what is staged), publish both datasets (one per core) and link the logs."""
    cfg, sim = params.teleop_demo, params.sim
    specs = plan_pick_place(cfg, params.hand_demos, load_catalog(paths.CATALOG), params.seed)
    schema = schema_of(params)
    salt = code_digest(*pick_place_code()) + repr(cfg.render)
    run = partial(pick_place_episode, sim, paths.CATALOG, MappingLimits.from_config(params.teleop), cfg.max_time_s,
                  cfg.render, _log(0).parent)  # fmt: skip
    out = TeleopDemoRun()
    for variant in cfg.variants:
        store = EpisodeStore(paths.teleop_demo_dataset(variant).staging, schema)
        mine = [s for s in specs if s.variant == variant]
        out.collection[variant] = collect(store, mine, run, workers, f"teleop demo ({VARIANT_LABELS[variant]})", salt)
    card = {"seed": params.seed, "teleop_demo": asdict(cfg), "teleop": asdict(params.teleop), "sim": asdict(sim)}
    logs = Path(paths.TELEOP_DEMO_LOGS)
    shutil.rmtree(logs, ignore_errors=True)
    logs.mkdir(parents=True)
    jobs = [(variant, schema, int(sim.control_hz), card) for variant in cfg.variants]
    for variant, roundtrip in zip(cfg.variants, map_ordered(_publish, jobs, workers, desc="publishing", unit="dataset")):
        out.mcap_roundtrip[variant] = roundtrip
    for variant in cfg.variants:
        store = EpisodeStore(paths.teleop_demo_dataset(variant).staging, schema)
        for index in store.done_indices():  # the logs travel with the datasets (hard links: no copy)
            os.link(_log(index), logs / f"{variant}_{index:06d}.mcap")
        out.metas[variant] = [store.meta(i) for i in store.done_indices()]
        out.rejected[variant] = list(store.rejected().values())
    out.log_bytes = int(sum(f.stat().st_size for f in logs.glob("*.mcap")))
    return out

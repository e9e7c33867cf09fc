"""The `sa_demos` collection: shared autonomy as the paper ran it, and full teleoperation beside it.

The simulated VR operator drives the arm through the relative motion mapping and the QP IK over
every object of the split; under shared autonomy DexGrasp-VLA drives the hand from the wrist camera
and touch (no privileged trigger: `PolicyTrigger`), under full teleoperation the operator's own
hand tracking does. Each object is attempted in rounds until it has its successful sessions per
variant (pipeline/rollout/attempts.py); attempt k of an object meets the same operator in both
variants, alternates the target region's side, and carries its own DART noise on the executed arm
target (pipeline/teleop/noise.py). Every session is recorded at 30 Hz (three cameras, language, arm
and hand state, tactile, actions, the commanded hand pose, provenance) and to MCAP; each published
dataset holds the successful sessions, and its logs convert back to its frames exactly. The kept
shared-autonomy sessions are then replayed open loop (pipeline/rollout/replay.py): the replay gate.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from dataclasses import asdict
from functools import partial
from pathlib import Path
from typing import Any

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import Params
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.data.episodes import EpisodeStore
from pipeline.data.mcap_convert import check_roundtrip
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import arm_hand_schema_for
from pipeline.data.schema import DatasetSchema
from pipeline.errors import DatasetError
from pipeline.operators.hand_teleop import sample_params as hand_teleop_params
from pipeline.operators.vr_operator import sample_params as operator_params
from pipeline.parallel import map_ordered
from pipeline.rollout.attempts import AttemptPlan, PublishedAttempts, collect_in_rounds
from pipeline.rollout.collect import file_digest
from pipeline.rollout.pick_place import VARIANT_LABELS, PickPlaceSpec, pick_place_code, pick_place_episode
from pipeline.rollout.replay import replay_session
from pipeline.rollout.teleop_demo import TeleopDemoRun
from pipeline.seeding import derive_seed, rng
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import Catalog, load_catalog
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.noise import NoiseParams

STREAM = "sa_demos"
DESCRIPTION = (
    "Shared autonomy as in the paper: the simulated VR operator drives the UR3e's hand through the relative motion "
    "mapping and QP IK while DexGrasp-VLA (force + spatial touch) drives the fingers from the wrist camera and touch; "
    "full teleoperation: the same operator also drives the fingers. Successful sessions only; DART noise on the "
    "executed arm targets, the operator's own targets recorded (command.ee_target)."
)


def copilot_path(params: Params) -> str:
    """The copilot's checkpoint: the hand_vla variant sa_demos.copilot_variant ('' for the force-adaptive copilot)."""
    cfg = params.sa_demos
    return paths.hand_vla_pretrained(cfg.copilot_variant) if cfg.copilot == "lerobot" else ""


def attempt_plan(params: Params, catalog: Catalog, variant: str) -> AttemptPlan:
    """The seeded attempts of one variant: attempt k of an object draws its operator, copilot parameters,
    noise and scene from (seed, object, k) alone, the same in both variants."""
    cfg, demo = params.sa_demos, params.teleop_demo
    targets = catalog.names(cfg.split)[: cfg.max_objects or None]
    path = copilot_path(params)

    def attempt(position: int, k: int) -> PickPlaceSpec:
        obj = targets[position]
        r = rng(params.seed, STREAM, obj, k)
        operator = dataclasses.replace(operator_params(r, demo.operator_ranges()), round_grasp_along_reach=cfg.round_grasp_along_reach)
        controller = controller_params(r, params.hand_demos.ranges("controller"))
        hand_teleop = hand_teleop_params(r, params.hand_demos.ranges("teleop"))
        noise = NoiseParams(position_m=float(r.uniform(*cfg.noise_position_m)), vertical_m=float(r.uniform(*cfg.noise_vertical_m)),
                            yaw_rad=float(r.uniform(*cfg.noise_yaw_rad)))  # fmt: skip
        side = (1 if (position + k) % 2 == 0 else -1) if cfg.balance_sides else None
        return PickPlaceSpec(
            index=k * len(targets) + position, variant=variant, object=obj, repeat=k, seed=derive_seed(params.seed, STREAM, obj, k),
            operator=operator, controller=controller, hand_teleop=hand_teleop, log_epoch=demo.log_epoch,
            copilot=cfg.copilot if variant == "shared" else "force_adaptive", copilot_path=path if variant == "shared" else "",
            noise=noise, target_side=side,
        )  # fmt: skip

    return AttemptPlan(targets, cfg.successes_per_object, cfg.max_attempts_per_object, attempt)


def schema_of(params: Params) -> DatasetSchema:
    sim = params.sim
    return arm_hand_schema_for(hand_spec(sim.hand), sim.cameras, (sim.image_height, sim.image_width))


def _logs(variant: str) -> Path:
    return Path(paths.SA_DEMOS_STAGING) / "logs" / variant


def _row(spec: PickPlaceSpec, meta: dict[str, Any]) -> dict[str, Any]:
    """The report's row of one session: outcome, operator attempts, where the operator stopped, copilot activations."""
    p = meta.get("params", {})
    return {
        "object": spec.object, "attempt": spec.attempt, "index": spec.index, "success": bool(meta["success"]), "rejected": str(meta.get("kind", "")),
        "target_side": spec.target_side, "noise_position_m": round(spec.noise.position_m, 5), "operator_attempts": p.get("attempts"),
        "gave_up": p.get("gave_up"), "phase": p.get("phase"), "duration_s": p.get("duration_s"), "copilot_grasps": p.get("copilot_grasps"),
        "held": bool(meta.get("signals", {}).get("held", False)),
    }  # fmt: skip


def _publish(job: tuple[str, DatasetSchema, int, dict]) -> dict[str, Any]:
    """Write and validate one variant's dataset (its successful sessions), then check its logs convert back exactly."""
    variant, schema, fps, card = job
    where = paths.sa_demos_dataset(variant)
    store = PublishedAttempts(EpisodeStore(where.staging, schema), successful_only=True)
    info = {"description": DESCRIPTION, "variant": VARIANT_LABELS[variant], "params": card,
            "note": "the operator is a simulated VR operator model (pipeline/operators/vr_operator.py), not a person"}  # fmt: skip
    publish_dataset(store, where, schema, fps, info, progress=False)
    return check_roundtrip(store, lambda i: _logs(variant) / f"session_{i:06d}.mcap", schema, fps)


def collect_sa_demos(params: Params, workers: int) -> tuple[TeleopDemoRun, dict[str, list[dict[str, Any]]]]:
    """Collect both variants in rounds (resuming what is staged), publish their datasets and link their
    logs; returns the sessions (as teleop_demo's report reads them) and every attempt's row per variant."""
    cfg, sim = params.sa_demos, params.sim
    catalog = load_catalog(paths.CATALOG)
    schema = schema_of(params)
    copilot = copilot_path(params)
    if copilot and not Path(copilot, "config.json").is_file():
        raise DatasetError(f"sa_demos.copilot_variant={cfg.copilot_variant!r}: no DexGrasp-VLA at {copilot}; run `dvc repro hand_vla@{cfg.copilot_variant}`")
    limits = MappingLimits.from_config(params.teleop)
    out, rows = TeleopDemoRun(), {}
    for variant in cfg.variants:
        code = pick_place_code(cfg.copilot if variant == "shared" else "force_adaptive")
        salt = code_digest(*code, "pipeline.rollout.sa_demos") + (file_digest(*sorted(p for p in Path(copilot).rglob("*") if p.is_file())) if copilot and variant == "shared" else "")
        store = EpisodeStore(paths.sa_demos_dataset(variant).staging, schema)
        worker = partial(pick_place_episode, sim, paths.CATALOG, limits, cfg.max_time_s, True, _logs(variant))
        done = collect_in_rounds(attempt_plan(params, catalog, variant), store, worker, workers, f"sa demos ({VARIANT_LABELS[variant]})", salt, _row)
        rows[variant], out.collection[variant] = done.rows, done.counts
        out.rejected[variant] = done.rejected
        out.metas[variant] = [store.meta(r["index"]) for r in done.rows if not r["rejected"]]
        if not any(r["success"] for r in done.rows):
            raise DatasetError(f"sa_demos: none of the {len(done.rows)} {VARIANT_LABELS[variant]} sessions placed its object; nothing to publish")
    card = {"seed": params.seed, "sa_demos": asdict(cfg), "teleop_demo": asdict(params.teleop_demo), "teleop": asdict(params.teleop), "sim": asdict(sim)}
    jobs = [(variant, schema, int(sim.control_hz), card) for variant in cfg.variants]
    for variant, roundtrip in zip(cfg.variants, map_ordered(_publish, jobs, workers, desc="publishing", unit="dataset")):
        out.mcap_roundtrip[variant] = roundtrip
    logs = Path(paths.SA_DEMOS_LOGS)
    shutil.rmtree(logs, ignore_errors=True)
    logs.mkdir(parents=True)
    for variant in cfg.variants:
        kept = PublishedAttempts(EpisodeStore(paths.sa_demos_dataset(variant).staging, schema), successful_only=True)
        for index in kept.done_indices():  # the logs travel with the datasets (hard links: no copy)
            os.link(_logs(variant) / f"session_{index:06d}.mcap", logs / f"{variant}_{index:06d}.mcap")
    out.log_bytes = int(sum(f.stat().st_size for f in logs.glob("*.mcap")))
    return out, rows


def replay_gate(params: Params, spaces: tuple[str, ...], workers: int) -> dict[str, Any]:
    """Replay every kept shared-autonomy session open loop in each action space: placed again, per space,
    against sa_demos.replay_gate. A dataset that fails the gate in the product's space reports no policy."""
    schema = schema_of(params)
    store = PublishedAttempts(EpisodeStore(paths.sa_demos_dataset("shared").staging, schema), successful_only=True)
    indices = store.done_indices()
    jobs = [(space, i) for space in spaces for i in indices]
    replay = partial(_replay, params.sim, paths.CATALOG, str(store.root), schema)
    results = map_ordered(replay, jobs, workers, desc="replay gate", unit="session")
    out: dict[str, Any] = {"gate": params.sa_demos.replay_gate, "sessions": len(indices)}
    for space in spaces:
        mine = [r for (s, _), r in zip(jobs, results, strict=True) if s == space]
        placed = sum(r["placed"] for r in mine)
        out[space] = {"placed": placed, "n": len(mine), "rate": round(placed / max(len(mine), 1), 4),
                      "passed": placed >= params.sa_demos.replay_gate * len(mine),
                      "failed_sessions": [i for (s, i), r in zip(jobs, results, strict=True) if s == space and not r["placed"]]}  # fmt: skip
    return out


def _replay(sim: Any, catalog_path: str, staging: str, schema: DatasetSchema, job: tuple[str, int]) -> dict[str, Any]:
    space, index = job
    episode = EpisodeStore(Path(staging), schema).load(index)
    return replay_session(sim, catalog_path, space, episode.meta, episode.frames)

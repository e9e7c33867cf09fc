"""One hand demonstration in handheld mode: the simulated operator brings the hand to a pre-grasp,
the hand slot (force-adaptive controller, simulated hand teleop, or any HandPolicy under test)
closes it, the operator lifts and holds.

Recording starts when the operator has placed the hand at the pre-grasp and the grasp begins (the
moment a person holding the hand would start it); the LSTM and DexGrasp-VLA learn from there on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, Params, SimConfig, replace
from pipeline.control.force_adaptive import ForceAdaptiveParams
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.grasp_planner import top_down_pregrasp
from pipeline.control.slots import HAND_POLICIES, HandPolicy, make_hand_policy, policy_module
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import hand_demos_schema_for, hand_frame, stack_frames
from pipeline.data.schema import Source
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.hand_teleop import sample_params as teleop_params
from pipeline.operators.handheld_operator import HandheldOperator, HandheldOperatorParams
from pipeline.operators.handheld_operator import sample_params as operator_params
from pipeline.paths import DatasetPaths
from pipeline.rollout.collect import collect
from pipeline.seeding import derive_seed, rng
from pipeline.sim.env import DexEnv, EnvOptions, object_in_hand
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import Catalog, cached_catalog, load_catalog
from pipeline.teleop.messages import HAND_STILL_RAD_S

HELD_MIN_LIFT_M = 0.08
SOURCE_POLICIES = {"controller": "force_adaptive", "teleop": "hand_teleop"}  # demo source -> hand policy


@dataclass(frozen=True)
class HandDemoSpec:
    """Everything that makes one episode what it is (all sampled by the stage from the seed)."""

    index: int
    source: str  # controller | teleop
    object: str
    seed: int
    operator: HandheldOperatorParams
    controller: ForceAdaptiveParams | HandTeleopParams


@dataclass
class HandDemo:
    frames: dict[str, np.ndarray]  # feature name -> (T, ...) arrays
    meta: dict = field(default_factory=dict)


def demo_policy(spec: HandDemoSpec, env: DexEnv) -> HandPolicy:
    """The hand policy a demonstration's source names, with the spec's sampled parameters."""
    if spec.source not in SOURCE_POLICIES:
        raise ValueError(f"unknown demo source {spec.source!r}; known: {', '.join(SOURCE_POLICIES)}")
    return make_hand_policy(SOURCE_POLICIES[spec.source], hand=env.hand, dt=env.dt, seed=spec.seed, params=spec.controller)


def run_hand_demo(sim: SimConfig, catalog: Catalog, spec: HandDemoSpec, policy: HandPolicy | None = None) -> HandDemo:
    """Run and record one demonstration. Frames follow pipeline.data.schema's hand_demos features.

    `policy` (any HandPolicy) replaces the spec's source in the hand slot, for closed-loop evaluation
    of policies on the same trials; its frames are labelled `Source.POLICY`.
    """
    env = DexEnv(replace(sim, render=False, tactile=True), catalog, EnvOptions(mode="handheld", scene="single", max_time_s=120.0))
    try:
        row = catalog.row(spec.object)
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object]})
        pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
        operator = HandheldOperator(spec.operator, pregrasp, rng(spec.seed, "operator"), env.dt)
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object], "hand_pose": operator.start_pose})
        source = Source.POLICY if policy is not None else Source.parse(spec.source)
        policy = policy if policy is not None else demo_policy(spec, env)
        idle = obs["hand_target"].copy()
        rows: list[dict[str, np.ndarray]] = []
        prev_q = obs["hand_qpos"].copy()
        info: dict = {}
        hold_in_hand, hold_force = [], []
        while operator.phase != "done":
            speed = float(np.abs(obs["hand_qpos"] - prev_q).max()) / env.dt
            prev_q = obs["hand_qpos"].copy()
            recording = operator.phase != "approach"
            closed = recording and len(rows) * env.dt > 0.3 and speed < HAND_STILL_RAD_S
            base = operator.step(hand_closed=closed)
            if operator.phase == "approach":
                action = idle
            else:
                if not rows:
                    policy.reset()
                action = policy.act(obs)
                rows.append(hand_frame(obs, action, source))
            if operator.phase == "hold":
                hold_in_hand.append(object_in_hand(obs))
                hold_force.append(float(obs["tactile_raw"][..., 0].sum()))
            obs, _, _, _, info = env.step({"base": base, "hand": action})
        s = info["success"]
        health = info["physics"] | {"rejected_commands": info["rejected_commands"]}
        held = bool(s["grasped"] and s["lift_m"] >= HELD_MIN_LIFT_M) and not health["unstable"]  # unstable = failed
        meta = {
            "episode_index": spec.index, "source": spec.source, "object": spec.object, "seed": spec.seed,
            "task": f"grasp the {spec.object}", "success": held, "lift_m": round(float(s["lift_m"]), 4),
            "hold_force_n": round(float(np.mean(hold_force)), 3) if hold_force else 0.0,
            "hold_slip_mm": round(1000 * float(np.linalg.norm(hold_in_hand[-1] - hold_in_hand[0])), 3) if len(hold_in_hand) > 1 else 0.0,
            "operator": spec.operator.as_dict(), "controller": spec.controller.as_dict(), "health": health,
        }  # fmt: skip
        return HandDemo(stack_frames(rows), meta)
    finally:
        env.close()


def hand_demo_episode(sim: SimConfig, catalog_path: str | Path, spec: HandDemoSpec) -> tuple[EpisodeMeta, dict]:
    """A collection worker: one demonstration as (EpisodeMeta, frames) for the episode store."""
    demo = run_hand_demo(sim, cached_catalog(catalog_path), spec)
    m = demo.meta
    meta = EpisodeMeta(
        index=spec.index, source=spec.source, task=m["task"], object_name=spec.object, seed=spec.seed,
        success=m["success"], signals={k: m[k] for k in ("lift_m", "hold_force_n", "hold_slip_mm")},
        params={"operator": m["operator"], "controller": m["controller"]}, health=m["health"],
    )  # fmt: skip
    return meta, demo.frames


def hand_demo_code() -> tuple[str, ...]:
    """The modules a demonstration runs (for the collection's code salt): this one and its policies'."""
    return (__name__, *(policy_module(HAND_POLICIES, name) for name in SOURCE_POLICIES.values()))


def plan_hand_demos(cfg: HandDemosConfig, catalog: Catalog, seed: int) -> list[HandDemoSpec]:
    """Every episode of the `hand_demos` collection, deterministic from the project seed.

    Controller demos come first, then teleop demos; each source cycles over the split's objects in
    a seeded order, so every object is grasped by both sources.
    """
    objects = catalog.names(cfg.split)
    specs: list[HandDemoSpec] = []
    for source, count in (("controller", cfg.n_controller), ("teleop", cfg.n_teleop)):
        order = rng(seed, "hand_demos", source, "objects").permutation(len(objects))
        for k in range(count):
            index = len(specs)
            r = rng(seed, "hand_demos", index)
            params = controller_params(r, cfg.ranges("controller")) if source == "controller" else teleop_params(r, cfg.ranges("teleop"))
            specs.append(HandDemoSpec(
                index=index, source=source, object=objects[int(order[k % len(objects)])],
                seed=derive_seed(seed, "hand_demos", index), operator=operator_params(r, cfg.ranges("operator")),
                controller=params,
            ))  # fmt: skip
    return specs


@dataclass
class CollectionRun:
    """What a collection produced: the staged episodes' metadata, the rejected episodes (unstable
    physics, invalid frames: their metadata, `kind` and `reason`), the dataset's summary, the counts."""

    metas: list[EpisodeMeta]
    rejected: list[dict]
    dataset: dict
    collection: dict[str, int]


def collect_hand_demos(params: Params, where: DatasetPaths, card_info: dict, workers: int) -> CollectionRun:
    """The `hand_demos` collection: plan, collect (resuming what is staged), publish the dataset."""
    specs = plan_hand_demos(params.hand_demos, load_catalog(paths.CATALOG), params.seed)
    schema = hand_demos_schema_for(hand_spec(params.sim.hand))
    store = EpisodeStore(where.staging, schema)
    worker = partial(hand_demo_episode, params.sim, paths.CATALOG)
    counts = collect(store, specs, worker, workers, "hand demos", code_digest(*hand_demo_code()))
    summary = publish_dataset(store, where, schema, int(params.sim.control_hz), card_info)
    return CollectionRun([store.meta(i) for i in store.done_indices()], list(store.rejected().values()), summary, counts)

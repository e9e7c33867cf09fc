"""One hand demonstration in handheld mode: the simulated operator brings the hand to a pre-grasp,
the hand slot (force-adaptive controller, simulated hand teleop, or any HandPolicy under test)
closes it, the operator lifts and holds.

Recording starts when the operator has placed the hand at the pre-grasp and the grasp begins (the
moment a person holding the hand would start it); the LSTM learns from there on. `run_handheld_grasp`
is the episode itself, for any scene (one object, or a clutter around the target) and `Recording`
(with the approach and a camera: what DexGrasp-VLA learns from, pipeline/rollout/hand_vla_demo.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, HandVLAEvalConfig, Params, SimConfig, replace
from pipeline.control.force_adaptive import ForceAdaptiveParams
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.grasp_planner import top_down_pregrasp
from pipeline.control.slots import HAND_POLICIES, HandPolicy, make_hand_policy, policy_module
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.recording import hand_demos_schema_for, hand_frame, stack_frames
from pipeline.data.schema import Source
from pipeline.operators.disturbance import DisturbanceOperator, protocol_windows
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.hand_teleop import sample_params as teleop_params
from pipeline.operators.handheld_operator import HandheldOperator, HandheldOperatorParams
from pipeline.operators.handheld_operator import sample_params as operator_params
from pipeline.paths import DatasetPaths
from pipeline.rollout.collect import collect
from pipeline.seeding import derive_seed, rng
from pipeline.sim.env import DexEnv, EnvOptions, object_in_hand
from pipeline.sim.hand import hand_spec
from pipeline.sim.hands.spec import HandSpec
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


def demo_policy(spec: HandDemoSpec, hand: HandSpec, dt: float) -> HandPolicy:
    """The hand policy a demonstration's source names, with the spec's sampled parameters."""
    if spec.source not in SOURCE_POLICIES:
        raise ValueError(f"unknown demo source {spec.source!r}; known: {', '.join(SOURCE_POLICIES)}")
    return make_hand_policy(SOURCE_POLICIES[spec.source], hand=hand, dt=dt, seed=spec.seed, params=spec.controller)


@dataclass(frozen=True)
class Recording:
    """What a handheld grasp records besides the grasp itself (the hand_demos default: nothing).

    approach: also the operator's reach to the pre-grasp, the hand held open (`Source.CONTROLLER`),
    so a policy without a trigger sees when to close. cameras: rendered into every observation of
    the episode and recorded in each frame (only worth it where every tick is recorded: `approach`).
    frames: False keeps no frames at all (`GraspRun.frames` is empty): an evaluation needs only the
    outcome, and its env then reads the taxels only on ticks where something asks for them
    (`DexEnv.defer_tactile`).
    """

    approach: bool = False
    cameras: tuple[str, ...] = ()
    frames: bool = True

    def __post_init__(self) -> None:
        if not self.frames and (self.approach or self.cameras):
            raise ValueError(f"Recording(frames=False) records nothing, so it takes no approach or cameras: {self}")


@dataclass(frozen=True)
class ClosedLoop:
    """How a policy under evaluation meets the episode (the demonstrations' default: triggered, no protocol).

    trigger: the policy starts when the operator reaches the pre-grasp, a moment read from the
    simulator (the LSTM, the force-adaptive controller); False: it drives the hand from the first
    tick and decides itself when to close (a VLA). cameras: rendered for the policy, only on ticks
    where it reads them (`reads_observation()`, when the policy has one). protocol: the occlusion
    protocol (docs/hand_vla_eval.md): the operator follows its fixed schedule, images go black and
    the object is pulled down in its windows.
    """

    trigger: bool = True
    cameras: tuple[str, ...] = ()
    protocol: HandVLAEvalConfig | None = None


def reads_observation(policy: HandPolicy) -> bool:
    """Whether the policy's next `act` reads the observation (a chunked policy reads it only when it plans)."""
    probe = getattr(policy, "reads_observation", None)
    return bool(probe()) if callable(probe) else True


@dataclass
class GraspRun:
    """One handheld grasp: its frames, whether it held, and what the success signals read."""

    frames: dict[str, np.ndarray]  # feature name -> (T, ...) arrays
    held: bool  # grasped, lifted >= HELD_MIN_LIFT_M and held, physics stable
    lift_m: float
    hold_force_n: float  # mean total normal taxel force while held
    hold_slip_mm: float  # how far the object moved in the hand while held
    health: dict  # physics warnings and rejected commands
    objects: tuple[str, ...]  # the scene's objects, the target first (a crowded clutter drops some)
    approach_frames: int  # frames before the policy took over (0 unless the approach is recorded)


def grasp_task(object_name: str) -> str:
    """The language instruction of a grasp: `"grasp the red mug"` (catalog names are "colour kind")."""
    return f"grasp the {object_name}"


def run_handheld_grasp(
    sim: SimConfig, catalog: Catalog, objects: Sequence[str], seed: int, operator_params: HandheldOperatorParams,
    policy: HandPolicy, source: Source, recording: Recording = Recording(), closed_loop: ClosedLoop = ClosedLoop(),
    env_class: Callable[[SimConfig, Catalog, EnvOptions], DexEnv] = DexEnv,
) -> GraspRun:  # fmt: skip
    """One grasp in handheld mode: the operator reaches the pre-grasp over `objects[0]` (the target;
    more objects make a clutter scene), `policy` drives the hand from there (frames labelled
    `source`), the operator lifts and holds. `seed` seeds the scene and the operator's tremor.
    `closed_loop`: an untriggered policy, the cameras it reads, the occlusion protocol. `env_class`:
    the simulator (any DexEnv with its constructor, e.g. pipeline.crosssim's BulletDexEnv)."""
    cameras = tuple(dict.fromkeys((*recording.cameras, *closed_loop.cameras)))
    render = bool(cameras)
    env_sim = replace(sim, render=render, tactile=True, cameras=cameras if render else sim.cameras)
    scene = "single" if len(objects) == 1 else "clutter"
    protocol = closed_loop.protocol
    occlusion = load = None
    if protocol is not None:
        occlusion, (start, end) = protocol_windows(operator_params, protocol)
        load = (start, end, protocol.load_fraction)
    env = env_class(env_sim, catalog, EnvOptions(mode="handheld", scene=scene, max_time_s=120.0, occlusion=occlusion, object_load=load))
    on_demand = render and not recording.cameras  # render only for the policy, when it reads them
    env.defer_tactile = not recording.frames  # nothing records the taxels: read them only where asked for
    try:
        row = catalog.row(objects[0])
        names = {"objects": list(objects)}
        env.render_images = False  # the probe reset only places the scene: nothing reads its images
        obs, _ = env.reset(seed=derive_seed(seed, "scene"), options=names)
        env.render_images = True
        pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
        if protocol is None:
            operator = HandheldOperator(operator_params, pregrasp, rng(seed, "operator"), env.dt)
        else:
            operator = DisturbanceOperator(operator_params, protocol, pregrasp, rng(seed, "operator"), env.dt)
        obs, info = env.reset(seed=derive_seed(seed, "scene"), options=names | {"hand_pose": operator.start_pose})
        placed = tuple(info["objects"])
        idle = obs["hand_target"].copy()
        rows: list[dict[str, np.ndarray]] = []
        grasp_ticks = approach_frames = at_pregrasp_ticks = 0
        prev_q = obs["hand_qpos"].copy()
        hold_in_hand, hold_force = [], []
        while operator.phase != "done":
            speed = float(np.abs(obs["hand_qpos"] - prev_q).max()) / env.dt
            prev_q = obs["hand_qpos"].copy()
            grasping = operator.phase != "approach"
            closed = grasping and at_pregrasp_ticks * env.dt > 0.3 and speed < HAND_STILL_RAD_S  # what the operator sees
            base = operator.step(hand_closed=closed)
            at_pregrasp_ticks += operator.phase != "approach"
            if operator.phase == "approach" and closed_loop.trigger:
                action = idle
                if recording.approach:
                    rows.append(hand_frame(obs, action, Source.CONTROLLER, recording.cameras))
                    approach_frames += 1
            else:
                if grasp_ticks == 0:
                    policy.reset()
                action = policy.act(obs)
                if recording.frames:
                    rows.append(hand_frame(obs, action, source, recording.cameras))
                grasp_ticks += 1
            if operator.phase in ("hold", "load"):  # held still (the occlusion protocol's last segment: under the pull)
                hold_in_hand.append(object_in_hand(obs))
                hold_force.append(float(obs["tactile_raw"][..., 0].sum()))
            if on_demand:
                env.render_images = reads_observation(policy)
            obs, _, _, _, info = env.step({"base": base, "hand": action})
        s = info["success"]
        health = info["physics"] | {"rejected_commands": info["rejected_commands"]}
        return GraspRun(
            frames=stack_frames(rows),
            held=bool(s["grasped"] and s["lift_m"] >= HELD_MIN_LIFT_M) and not health["unstable"],  # unstable = failed
            lift_m=round(float(s["lift_m"]), 4),
            hold_force_n=round(float(np.mean(hold_force)), 3) if hold_force else 0.0,
            hold_slip_mm=round(1000 * float(np.linalg.norm(hold_in_hand[-1] - hold_in_hand[0])), 3) if len(hold_in_hand) > 1 else 0.0,
            health=health, objects=placed, approach_frames=approach_frames,
        )  # fmt: skip
    finally:
        env.close()


def run_hand_demo(
    sim: SimConfig, catalog: Catalog, spec: HandDemoSpec, policy: HandPolicy | None = None,
    env_class: Callable[[SimConfig, Catalog, EnvOptions], DexEnv] = DexEnv,
) -> HandDemo:  # fmt: skip
    """Run and record one demonstration. Frames follow pipeline.data.schema's hand_demos features.

    `policy` (any HandPolicy) replaces the spec's source in the hand slot, for closed-loop evaluation
    of policies on the same trials; its frames are labelled `Source.POLICY`. `env_class`: the
    simulator (default MuJoCo's DexEnv).
    """
    source = Source.POLICY if policy is not None else Source.parse(spec.source)
    if policy is None:
        policy = demo_policy(spec, hand_spec(sim.hand), 1.0 / sim.control_hz)
    run = run_handheld_grasp(sim, catalog, (spec.object,), spec.seed, spec.operator, policy, source, env_class=env_class)
    meta = {
        "episode_index": spec.index, "source": spec.source, "object": spec.object, "seed": spec.seed,
        "task": grasp_task(spec.object), "success": run.held, "lift_m": run.lift_m, "hold_force_n": run.hold_force_n,
        "hold_slip_mm": run.hold_slip_mm, "operator": spec.operator.as_dict(), "controller": spec.controller.as_dict(),
        "health": run.health,
    }  # fmt: skip
    return HandDemo(run.frames, meta)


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

"""One teleoperated pick-and-place in arm mode: the simulated VR operator drives the UR3e through the
relative motion mapping and QP IK (the arm slot), and either a hand copilot (shared autonomy) or the
operator's own hand tracking (full teleoperation) drives the fingers (the hand slot); the session is
recorded to MCAP.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.config import HandDemosConfig, SimConfig, TeleopDemoConfig, replace
from pipeline.control.force_adaptive import ForceAdaptiveParams
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.ik import ArmIK
from pipeline.control.slots import HAND_POLICIES, make_hand_policy, policy_module
from pipeline.data.episodes import EpisodeMeta
from pipeline.operators.hand_teleop import HandTeleopParams
from pipeline.operators.hand_teleop import sample_params as hand_teleop_params
from pipeline.operators.vr_operator import SimulatedVROperator, VROperatorParams
from pipeline.operators.vr_operator import sample_params as operator_params
from pipeline.operators.workload import commanded_dof
from pipeline.seeding import derive_seed, rng
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import Catalog, cached_catalog
from pipeline.rollout.hand_demo import grasp_task
from pipeline.sim.world import ARM_BASE_POS
from pipeline.teleop.arm_slot import OperatorArm
from pipeline.teleop.copilot import HandCopilot, HandSlot, OperatorHand, PolicyTrigger, ProximityTrigger
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.noise import CommandNoise, NoiseParams
from pipeline.teleop.session import SessionResult, run_session

VARIANT_LABELS = {"shared": "shared autonomy", "full": "full teleoperation"}
VARIANT_SOURCES = {"shared": "copilot", "full": "teleop"}  # who drove the hand: the episode's source
COPILOT = "force_adaptive"  # the default copilot: the force-adaptive controller on the privileged proximity trigger
COPILOTS = (COPILOT, "lerobot")  # lerobot: a LeRobot hand policy (DexGrasp-VLA) that decides its grasps itself


@dataclass(frozen=True)
class PickPlaceSpec:
    """Everything that makes one session what it is (sampled by the stage from the seed)."""

    index: int
    variant: str  # shared | full
    object: str
    repeat: int
    seed: int
    operator: VROperatorParams
    controller: ForceAdaptiveParams  # the copilot (shared autonomy)
    hand_teleop: HandTeleopParams  # the operator's hand (full teleoperation)
    log_epoch: str  # the session log's time 0 (teleop_demo.log_epoch, ISO 8601 UTC)
    copilot: str = COPILOT  # shared autonomy's hand policy (COPILOTS)
    copilot_path: str = ""  # copilot lerobot: its pretrained_model folder (with its tactile latent step)
    noise: NoiseParams = NoiseParams()  # DART noise on the executed arm targets (pipeline/teleop/noise.py)
    target_side: int | None = None  # +1 / -1: the side of the target region (None: the scene draws it)

    @property
    def target(self) -> str:  # the target object, as a collection in rounds names it (pipeline/rollout/attempts.py)
        return self.object

    @property
    def attempt(self) -> int:
        return self.repeat


def task_text(obj: str) -> str:
    return f"pick up the {obj} and place it in the target region"


def hand_slot(spec: PickPlaceSpec, env: DexEnv) -> HandSlot:
    """The copilot under shared autonomy, the operator's hand tracking under full teleoperation. The
    force-adaptive copilot closes on the proximity trigger (privileged object pose); a LeRobot copilot
    (DexGrasp-VLA) sees the wrist camera and touch and decides for itself, told "grasp the <object>"."""
    if spec.variant == "full":
        return OperatorHand()
    if spec.copilot == COPILOT:
        policy = make_hand_policy(COPILOT, hand=env.hand, dt=env.dt, seed=spec.seed, params=spec.controller)
        return HandCopilot(env.hand, policy, ProximityTrigger(env.hand, env.dt))
    if spec.copilot not in COPILOTS:
        raise ValueError(f"unknown copilot {spec.copilot!r}; known: {', '.join(COPILOTS)}")
    policy = make_hand_policy(spec.copilot, hand=env.hand, dt=env.dt, seed=spec.seed, path=spec.copilot_path, task=grasp_task(spec.object))
    return HandCopilot(env.hand, policy, PolicyTrigger())


def run_pick_place(
    sim: SimConfig, catalog: Catalog, spec: PickPlaceSpec, limits: MappingLimits, max_time_s: float,
    log_path: Path | None = None, render: bool = False, recorder_type: Callable[..., Any] = SessionRecorder,
    placement: str = "default", companions: Sequence[str] = (),
) -> SessionResult:  # fmt: skip
    """Run and record one session; `meta` carries success, timing and the operator's workload.

    recorder_type: what writes the log at `log_path` (SessionRecorder's arguments, the spec's epoch
    included); benchmarks/session_logs.py passes one that writes several formats of the same session.
    placement: the scene's target placement (default, corner, orientation); companions: other objects
    on the table (at most 3: the pick_place scene holds 1..4)."""
    options = EnvOptions(mode="arm", scene="pick_place", max_time_s=max_time_s + 5, placement=placement)
    if spec.variant == "shared" and spec.copilot != COPILOT and not render:
        raise ValueError(f"copilot {spec.copilot!r} sees the wrist camera: run the session with render=True")
    env = DexEnv(replace(sim, render=render, tactile=True), catalog, options)
    recorder = None
    try:
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object, *companions], "target_side": spec.target_side})
        row = catalog.row(spec.object)
        operator = SimulatedVROperator(
            spec.operator, env.hand, (row.size_x, row.size_y, row.size_z), rng(spec.seed, "vr_operator"),
            variant=spec.variant, hand_teleop=spec.hand_teleop, arm_base_xy=ARM_BASE_POS[:2],
        )  # fmt: skip
        hand = hand_slot(spec, env)
        if log_path is not None:
            cams = tuple(c for c in env.sim.cameras if f"image_{c}" in obs)
            recorder = recorder_type(
                Path(log_path), arm_joints=UR.JOINTS, hand_joints=[a.joint for a in env.hand.actuators],
                fingers=env.hand.finger_names, cameras=cams, metadata=session_metadata(spec) | {"target_region": list(env.layout.target_region or ())},
                epoch=spec.log_epoch,
            )  # fmt: skip
        noise = CommandNoise(spec.noise, rng(spec.seed, "dart"), 1.0 / operator.rate_hz) if spec.noise.active else None
        arm = OperatorArm(operator, ArmIK(sim.hand, 1.0 / operator.rate_hz), limits, obs["arm_target"], sim.control_hz, noise=noise)
        result = run_session(env, obs, arm, hand, recorder=recorder, max_time_s=max_time_s)
        signals = result.meta.pop("success")
        result.meta |= {
            "success": bool(signals.get("placed", False)) and not result.meta["health"]["unstable"],  # unstable = failed
            "signals": signals, "attempts": operator.attempts,
            "gave_up": operator.gave_up, "active_s": round(operator.active_s, 4),
            "dof": commanded_dof(env.hand, full_teleop=spec.variant == "full"), "operator_done": operator.done,
            "copilot_grasps": int(getattr(hand, "grasps", 0)), "phase": operator.phase,
        }  # fmt: skip
        if recorder is not None:
            recorder.close(dict(result.meta))
            recorder = None
        return result
    finally:
        if recorder is not None:
            recorder.close({"aborted": True})
        env.close()


def session_metadata(spec: PickPlaceSpec) -> dict[str, Any]:
    return {
        "index": spec.index, "variant": spec.variant, "object": spec.object, "repeat": spec.repeat, "seed": spec.seed,
        "task": task_text(spec.object), "operator": spec.operator.as_dict(), "controller": spec.controller.as_dict(),
        "hand_teleop": spec.hand_teleop.as_dict(), "operator_model": "simulated VR operator (pipeline/operators/vr_operator.py)",
        "copilot": spec.copilot, "copilot_path": spec.copilot_path, "noise": spec.noise.as_dict(), "target_side": spec.target_side,
    }  # fmt: skip


def pick_place_episode(
    sim: SimConfig, catalog_path: str | Path, limits: MappingLimits, max_time_s: float, render: bool, logs: str | Path,
    spec: PickPlaceSpec,
) -> tuple[EpisodeMeta, dict]:  # fmt: skip
    """A collection worker: one session, its log at `logs/session_<index>.mcap`, as (EpisodeMeta, frames)."""
    log = Path(logs) / f"session_{spec.index:06d}.mcap"
    log.parent.mkdir(parents=True, exist_ok=True)
    result = run_pick_place(sim, cached_catalog(catalog_path), spec, limits, max_time_s, log_path=log, render=render)
    m = result.meta
    meta = EpisodeMeta(
        index=spec.index, source=VARIANT_SOURCES[spec.variant], task=task_text(spec.object),
        object_name=spec.object, seed=spec.seed, success=m["success"], signals=m["signals"],
        params={k: m[k] for k in ("duration_s", "attempts", "gave_up", "active_s", "dof", "stale_samples", "anchors", "copilot_grasps", "phase")}
        | {"variant": spec.variant, "repeat": spec.repeat, "log": log.name, "operator": spec.operator.as_dict(),
           "controller": spec.controller.as_dict(), "hand_teleop": spec.hand_teleop.as_dict(), "copilot": spec.copilot,
           "noise": spec.noise.as_dict(), "target_side": spec.target_side},
        events=m["events"], health=m["health"],
    )  # fmt: skip
    return meta, result.frames


def pick_place_code(copilot: str = COPILOT) -> tuple[str, ...]:
    """The modules a session runs (for the collection's code salt): this one and its copilot's."""
    return (__name__, policy_module(HAND_POLICIES, copilot))


def default_spec(index: int, variant: str, obj: str, seed: int) -> PickPlaceSpec:
    """A spec with the default operator, controller, hand teleop and log epoch (for tests and quick trials)."""
    return PickPlaceSpec(index, variant, obj, 0, seed, VROperatorParams(), ForceAdaptiveParams(), HandTeleopParams(),
                         TeleopDemoConfig().log_epoch)  # fmt: skip


def plan_pick_place(cfg: TeleopDemoConfig, hand_demos: HandDemosConfig, catalog: Catalog, seed: int) -> list[PickPlaceSpec]:
    """Every session of the `teleop_demo` collection, deterministic from the project seed.

    hand_demos: the copilot's and the operator's hand ranges. For each variant, every object of the
    split `repeats` times; session k of an object meets the same sampled operator (arm behaviour) in
    both variants, so the variants differ only in who drives the hand.
    """
    specs: list[PickPlaceSpec] = []
    for variant in cfg.variants:
        for repeat in range(cfg.repeats):
            for obj in catalog.names(cfg.split)[: cfg.max_objects or None]:
                r = rng(seed, "teleop_demo", obj, repeat)
                specs.append(PickPlaceSpec(
                    index=len(specs), variant=variant, object=obj, repeat=repeat,
                    seed=derive_seed(seed, "teleop_demo", obj, repeat),
                    operator=operator_params(r, cfg.operator_ranges()),
                    controller=controller_params(r, hand_demos.ranges("controller")),
                    hand_teleop=hand_teleop_params(r, hand_demos.ranges("teleop")), log_epoch=cfg.log_epoch,
                ))  # fmt: skip
    return specs

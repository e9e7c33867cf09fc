"""One teleoperated pick-and-place in arm mode: the simulated VR operator drives the UR3e through the
relative motion mapping and QP IK, and either a hand copilot (shared autonomy) or the operator's own
hand tracking (full teleoperation) drives the fingers; the session is recorded to MCAP.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any


from pipeline.config import SimConfig, replace
from pipeline.control.force_adaptive import ForceAdaptiveController, ForceAdaptiveParams
from pipeline.control.ik import ArmIK
from pipeline.seeding import derive_seed, rng
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import Catalog
from pipeline.sim.world import ARM_BASE_POS
from pipeline.teleop.copilot import HandCopilot, ProximityTrigger
from pipeline.teleop.hand_teleop import HandTeleopParams
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.session import SessionResult, run_session
from pipeline.teleop.vr_operator import SimulatedVROperator, VROperatorParams
from pipeline.teleop.workload import ARM_DOF

VARIANT_LABELS = {"shared": "shared autonomy", "full": "full teleoperation"}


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


def task_text(obj: str) -> str:
    return f"pick up the {obj} and place it in the target region"


def run_pick_place(
    sim: SimConfig, catalog: Catalog, spec: PickPlaceSpec, limits: MappingLimits, max_time_s: float,
    log_path: Path | None = None, render: bool = False,
) -> SessionResult:  # fmt: skip
    """Run and record one session; `meta` carries success, timing and the operator's workload."""
    env = DexEnv(replace(sim, render=render, tactile=True), catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=max_time_s + 5))
    recorder = None
    try:
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object]})
        row = catalog.row(spec.object)
        operator = SimulatedVROperator(
            spec.operator, env.hand, (row.size_x, row.size_y, row.size_z), rng(spec.seed, "vr_operator"),
            variant=spec.variant, hand_teleop=spec.hand_teleop, arm_base_xy=ARM_BASE_POS[:2],
        )  # fmt: skip
        copilot = None
        if spec.variant == "shared":
            copilot = HandCopilot(env.hand, ForceAdaptiveController(env.hand, spec.controller, env.dt), ProximityTrigger(env.hand, env.dt))
        if log_path is not None:
            from pipeline.teleop.recorder import SessionRecorder

            cams = tuple(c for c in env.sim.cameras if f"image_{c}" in obs)
            recorder = SessionRecorder(
                Path(log_path), arm_joints=UR.JOINTS, hand_joints=[a.joint for a in env.hand.actuators],
                fingers=env.hand.finger_names, cameras=cams, metadata=session_metadata(spec),
            )  # fmt: skip
        ik = ArmIK(sim.hand, 1.0 / operator.rate_hz)
        result = run_session(env, obs, operator, copilot, ik, limits, recorder=recorder, max_time_s=max_time_s)
        signals = result.meta.pop("success")
        dof = ARM_DOF + (len(env.hand.actuators) if spec.variant == "full" else 0)
        result.meta |= {
            "success": bool(signals.get("placed", False)), "signals": signals, "attempts": operator.attempts,
            "gave_up": operator.gave_up, "active_s": round(operator.active_s, 4), "dof": dof,
            "operator_done": operator.done,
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
        "hand_teleop": spec.hand_teleop.as_dict(), "operator_model": "simulated VR operator (pipeline/teleop/vr_operator.py)",
    }  # fmt: skip


def default_spec(index: int, variant: str, obj: str, seed: int) -> PickPlaceSpec:
    """A spec with the default operator, controller and hand teleop (for tests and quick trials)."""
    return PickPlaceSpec(index, variant, obj, 0, seed, VROperatorParams(), ForceAdaptiveParams(), HandTeleopParams())


def plan_pick_place(cfg, hand_demos, catalog: Catalog, seed: int) -> list[PickPlaceSpec]:
    """Every session of the `teleop_demo` collection, deterministic from the project seed.

    cfg: TeleopDemoConfig; hand_demos: HandDemosConfig (the copilot's and the operator's hand ranges).
    For each variant, every object of the split `repeats` times; session k of an object meets the
    same sampled operator (arm behaviour) in both variants, so the variants differ only in who
    drives the hand.
    """
    from pipeline.control.force_adaptive import sample_params as controller_params
    from pipeline.teleop.hand_teleop import sample_params as hand_teleop_params
    from pipeline.teleop.vr_operator import sample_params as operator_params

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
                    hand_teleop=hand_teleop_params(r, hand_demos.ranges("teleop")),
                ))  # fmt: skip
    return specs

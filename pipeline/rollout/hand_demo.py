"""One hand demonstration in handheld mode: the simulated operator brings the hand to a pre-grasp,
a hand controller (force-adaptive or simulated hand teleop) closes it, the operator lifts and holds.

Recording starts when the operator has placed the hand at the pre-grasp and the grasp begins (the
moment a person holding the hand would start it); the LSTM and DexGrasp-VLA learn from there on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.config import HandDemosConfig, SimConfig, replace
from pipeline.control.force_adaptive import ForceAdaptiveController, ForceAdaptiveParams
from pipeline.data.schema import HAND_SOURCE, Source
from pipeline.seeding import derive_seed, rng
from pipeline.sim.env import DexEnv, EnvOptions, object_in_hand
from pipeline.sim.grasp_planner import top_down_pregrasp
from pipeline.sim.objects import Catalog
from pipeline.teleop.hand_teleop import HandTeleoperator, HandTeleopParams
from pipeline.teleop.handheld_operator import HandheldOperator, HandheldOperatorParams

SOURCES = ("controller", "teleop")
HELD_MIN_LIFT_M = 0.08
CLOSED_SPEED = 0.05  # rad/s: the operator sees the fingers have stopped moving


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


def make_controller(spec: HandDemoSpec, env: DexEnv):
    if spec.source == "controller":
        return ForceAdaptiveController(env.hand, spec.controller, env.dt)  # type: ignore[arg-type]
    if spec.source == "teleop":
        return HandTeleoperator(env.hand, spec.controller, rng(spec.seed, "hand_teleop"), env.dt)  # type: ignore[arg-type]
    raise ValueError(f"unknown demo source {spec.source!r}; known: {', '.join(SOURCES)}")


def run_hand_demo(sim: SimConfig, catalog: Catalog, spec: HandDemoSpec, controller=None) -> HandDemo:
    """Run and record one demonstration. Frames follow pipeline.data.schema's hand_demos features.

    `controller` (any hand controller with reset() and act(), see `act_on`) replaces the spec's
    source, for closed-loop evaluation of policies on the same trials.
    """
    env = DexEnv(replace(sim, render=False, tactile=True), catalog, EnvOptions(mode="handheld", scene="single", max_time_s=120.0))
    try:
        row = catalog.row(spec.object)
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object]})
        pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
        operator = HandheldOperator(spec.operator, pregrasp, rng(spec.seed, "operator"), env.dt)
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [spec.object], "hand_pose": operator.start_pose})
        source_code = int(Source.POLICY if controller is not None else Source.parse(spec.source))
        controller = controller if controller is not None else make_controller(spec, env)
        idle = obs["hand_target"].copy()
        rows: list[dict[str, np.ndarray]] = []
        prev_q = obs["hand_qpos"].copy()
        info: dict = {}
        hold_in_hand, hold_force = [], []
        while operator.phase != "done":
            speed = float(np.abs(obs["hand_qpos"] - prev_q).max()) / env.dt
            prev_q = obs["hand_qpos"].copy()
            recording = operator.phase != "approach"
            closed = recording and len(rows) * env.dt > 0.3 and speed < CLOSED_SPEED
            base = operator.step(hand_closed=closed)
            if operator.phase == "approach":
                action = idle
            else:
                if not rows:
                    controller.reset()
                action = act_on(controller, obs)
                rows.append(_frame(obs, action, source_code))
            if operator.phase == "hold":
                hold_in_hand.append(object_in_hand(obs))
                hold_force.append(float(obs["tactile_raw"][..., 0].sum()))
            obs, _, _, _, info = env.step({"base": base, "hand": action})
        s = info["success"]
        held = bool(s["grasped"] and s["lift_m"] >= HELD_MIN_LIFT_M)
        frames = {k: np.stack([r[k] for r in rows]) for k in rows[0]}
        meta = {
            "episode_index": spec.index, "source": spec.source, "object": spec.object, "seed": spec.seed,
            "task": f"grasp the {spec.object}", "success": held, "lift_m": round(float(s["lift_m"]), 4),
            "hold_force_n": round(float(np.mean(hold_force)), 3) if hold_force else 0.0,
            "hold_slip_mm": round(1000 * float(np.linalg.norm(hold_in_hand[-1] - hold_in_hand[0])), 3) if len(hold_in_hand) > 1 else 0.0,
            "operator": spec.operator.as_dict(), "controller": spec.controller.as_dict(),
        }  # fmt: skip
        return HandDemo(frames, meta)
    finally:
        env.close()


def act_on(controller, obs: dict) -> np.ndarray:
    """One hand action from any hand controller: those that take the LSTM's inputs (q, tau,
    resultant forces) declare `inputs = "proprio_force"`; the others read q and raw tactile."""
    if getattr(controller, "inputs", "") == "proprio_force":  # e.g. LSTMHandController
        return controller.act(obs["hand_qpos"], obs["hand_effort"], obs["tactile_force"])
    return controller.act(obs["hand_qpos"], obs["tactile_raw"])


def _frame(obs: dict, action: np.ndarray, source: int) -> dict[str, np.ndarray]:
    return {
        HAND_SOURCE: np.array([source], dtype=np.int64),
        "observation.state": obs["hand_qpos"],
        "observation.effort": obs["hand_effort"],
        "observation.tactile.raw": obs["tactile_raw"],
        "observation.tactile.force": obs["tactile_force"],
        "observation.tactile.slip": obs["tactile_slip"],
        "action": np.asarray(action, dtype=np.float32),
    }


def plan_hand_demos(cfg: HandDemosConfig, catalog: Catalog, seed: int) -> list[HandDemoSpec]:
    """Every episode of the `hand_demos` collection, deterministic from the project seed.

    Controller demos come first, then teleop demos; each source cycles over the split's objects in
    a seeded order, so every object is grasped by both sources.
    """
    from pipeline.control.force_adaptive import sample_params as controller_params
    from pipeline.teleop.hand_teleop import sample_params as teleop_params
    from pipeline.teleop.handheld_operator import sample_params as operator_params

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

"""Closed-loop evaluation of hand policies on the `hand_vla_eval` plan (docs/hand_vla_eval.md):
clutter grasping and the occlusion protocol, the same trials for every policy.

A contender names a hand policy in the registry; `trigger` says whether it waits for the simulator's
pre-grasp moment (the LSTM, the force-adaptive controller) or drives the hand from the first tick
and decides itself when to close (the VLAs). A VLA sees the wrist camera, rendered only on the
ticks where it plans. Every number depends on the simulated handheld operator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline import paths
from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, HandVLAEvalConfig, SimConfig
from pipeline.control.force_adaptive import sample_params as controller_params
from pipeline.control.slots import HAND_POLICIES, make_hand_policy, policy_module
from pipeline.data.schema import Source
from pipeline.errors import ConfigError
from pipeline.eval.hand_vla_plan import GraspTrial
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.rollout.hand_demo import ClosedLoop, Recording, grasp_task, run_handheld_grasp
from pipeline.seeding import rng
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import WRIST_CAMERA, hand_spec
from pipeline.sim.objects import Catalog, cached_catalog

NO_FRAMES = Recording(frames=False)  # a trial keeps its outcome only: the env reads the taxels only where asked for


@dataclass(frozen=True)
class HandContender:
    """A hand policy under evaluation. `label` names it in the tables (default: the registry name).

    trigger: starts at the simulator's pre-grasp moment (marked in the tables). cameras: what it reads.
    sampled_controller: draw force-adaptive parameters per trial from the demos' ranges (the baseline
    meets the same spread of controllers it was demonstrated with). language: give the trial's
    instruction as the `task` option (LeRobot policies).
    """

    policy: str
    label: str = ""
    options: dict[str, Any] = field(default_factory=dict)
    trigger: bool = False
    cameras: tuple[str, ...] = ()
    sampled_controller: bool = False
    language: bool = False

    @property
    def name(self) -> str:
        return self.label or self.policy


def contenders(variants: tuple[str, ...]) -> list[HandContender]:
    """hand_vla_eval's field: the VLAs (untriggered, wrist camera, the trial's instruction) and the two
    triggered baselines, the LSTM expert and the force-adaptive controller."""
    vlas = [
        HandContender("lerobot", label=f"vla_{v}", cameras=(WRIST_CAMERA,), language=True, options={"path": paths.hand_vla_pretrained(v)})
        for v in variants
    ]
    return [*vlas, HandContender("lstm", options={"checkpoint": paths.LSTM_HAND_MODEL}, trigger=True),
            HandContender("force_adaptive", trigger=True, sampled_controller=True)]  # fmt: skip


def named_contenders(variants: tuple[str, ...], names: list[str] | tuple[str, ...], source: str) -> list[HandContender]:
    """The contenders called `names`, in that order; a ConfigError naming `source` (where the names
    came from) for one that is not a contender."""
    field = {c.name: c for c in contenders(variants)}
    unknown = [n for n in names if n not in field]
    if unknown:
        raise ConfigError(f"{source}: {unknown} are not hand_vla_eval's contenders; known: {sorted(field)}")
    return [field[n] for n in names]


def run_trial(
    sim: SimConfig, catalog_path: str, demos: HandDemosConfig, protocol_cfg: HandVLAEvalConfig, contender: HandContender,
    trial: GraspTrial, env_class: Callable[[SimConfig, Catalog, EnvOptions], DexEnv] = DexEnv,
) -> dict[str, Any]:  # fmt: skip
    """One trial's row: `contender` in the hand slot of `trial`, in `env_class`'s simulator (default MuJoCo)."""
    options = dict(contender.options)
    if contender.sampled_controller:
        options["params"] = controller_params(rng(trial.seed, "controller"), demos.ranges("controller"))
    if contender.language:
        options["task"] = grasp_task(trial.target)
    policy = make_hand_policy(contender.policy, hand=hand_spec(sim.hand), dt=1.0 / sim.control_hz, seed=trial.seed, **options)
    closed_loop = ClosedLoop(trigger=contender.trigger, cameras=contender.cameras, protocol=protocol_cfg if trial.protocol == "occlusion" else None)
    catalog = cached_catalog(catalog_path)
    run = run_handheld_grasp(sim, catalog, trial.objects, trial.seed, trial.operator, policy, Source.POLICY, NO_FRAMES, closed_loop, env_class)
    return {
        "policy": contender.name, "triggered": contender.trigger, "protocol": trial.protocol, "split": trial.split,
        "object": trial.target, "trial": trial.index, "n_objects": len(run.objects), "success": run.held,
        "lift_m": run.lift_m, "hold_force_n": run.hold_force_n, "hold_slip_mm": run.hold_slip_mm,
        "sim_unstable": bool(run.health["unstable"]), "rejected_actions": int(getattr(policy, "rejected", 0)),
    }  # fmt: skip  (an unstable trial is a failed one)


def _trial(job: tuple[SimConfig, str, HandDemosConfig, HandVLAEvalConfig, HandContender, GraspTrial]) -> dict[str, Any]:
    return run_trial(*job)


def evaluate(
    sim: SimConfig, catalog_path: Path, demos: HandDemosConfig, cfg: HandVLAEvalConfig, trials: list[GraspTrial],
    contenders: list[HandContender], workers: int, staging: str | Path,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every (trial, contender) in parallel workers, one row each. Finished trials are kept in
    `staging`, salted with the code and the checkpoints they load: an interrupted evaluation resumes."""
    names = [c.name for c in contenders]
    if len(set(names)) != len(names):
        raise ValueError(f"contender names must be unique, got {names}")
    jobs = [(sim, str(catalog_path), demos, cfg, c, t) for t in trials for c in contenders]
    modules = {__name__, "pipeline.rollout.hand_demo", *(policy_module(HAND_POLICIES, c.policy) for c in contenders)}
    checkpoints = [p for c in contenders for v in c.options.values() if isinstance(v, (str, Path)) for p in checkpoint_files(Path(v))]
    salt = code_digest(*sorted(modules)) + file_digest(*checkpoints)
    return resumable_map(_trial, jobs, workers, staging, "hand VLA eval", salt)


def checkpoint_files(path: Path) -> list[Path]:
    """A checkpoint file, or every file of a checkpoint folder (a LeRobot pretrained_model/)."""
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]

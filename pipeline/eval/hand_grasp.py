"""Closed-loop hand-grasp evaluation in handheld mode: the same simulated operator and the same trials
(seeded once) for every compared hand policy, on training and unseen objects.

Each trial is one hand demonstration episode (pipeline/rollout/hand_demo.py) with the policy under
test in the hand slot, built by name from the hand-policy registry. The baselines keep the
parameters the trial plan sampled for them (force-adaptive settings, a simulated hand teleoperator);
a learned policy gets its checkpoint. Every number depends on the simulated operator model;
pipeline/reports/hand_grasp.py turns the trial rows into the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from dataclasses import replace as dc_replace
from pathlib import Path
from typing import Any

from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, SimConfig
from pipeline.control.slots import HAND_POLICIES, make_hand_policy, policy_module
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.rollout.hand_demo import HandDemoSpec, plan_hand_demos, run_hand_demo
from pipeline.seeding import derive_seed
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import Catalog, cached_catalog, load_catalog


@dataclass(frozen=True)
class Contender:
    """A hand policy under evaluation: its registry name and the options its factory takes.

    `params_from_trial`: take the parameters the trial plan sampled for this baseline (the
    force-adaptive controller's, the simulated hand teleoperator's) instead of fixed options.
    """

    policy: str
    options: dict[str, Any] = field(default_factory=dict)
    params_from_trial: str | None = None  # "controller" | "teleop": which of the trial pair's specs


def plan_trials(cfg: HandDemosConfig, catalog: Catalog, seed: int, split: str, n_trials: int) -> list[tuple[HandDemoSpec, HandDemoSpec]]:
    """`n_trials` trials over `split`'s objects, sampled once from the seed (apart from the
    demonstrations' streams). A trial is an object, an operator and a scene seed; it comes as a
    pair of specs that differ only in the baseline that fills the hand slot (force-adaptive
    parameters, or simulated hand-teleop parameters)."""
    plan_cfg = dc_replace(cfg, split=split, n_controller=n_trials, n_teleop=n_trials)
    specs = plan_hand_demos(plan_cfg, catalog, derive_seed(seed, "hand_grasp_eval", split))
    pairs = []
    for c, t in zip(specs[:n_trials], specs[n_trials:]):
        trial = dc_replace(c, index=len(pairs), object=t.object, operator=t.operator, seed=t.seed)
        pairs.append((trial, dc_replace(t, index=len(pairs), source="teleop")))
    return pairs


def _trial(job: tuple[SimConfig, str, Contender, HandDemoSpec, str]) -> dict[str, Any]:
    return run_trial(*job)


def run_trial(
    sim: SimConfig, catalog_path: str, contender: Contender, spec: HandDemoSpec, split: str,
    env_class: Callable[[SimConfig, Catalog, EnvOptions], DexEnv] = DexEnv,
) -> dict[str, Any]:  # fmt: skip
    """One trial's row: `contender` in the hand slot of `spec`'s episode, in `env_class`'s simulator (default MuJoCo)."""
    hand = hand_spec(sim.hand)
    options = dict(contender.options)
    if contender.params_from_trial is not None:
        options["params"] = spec.controller
    policy = make_hand_policy(contender.policy, hand=hand, dt=1.0 / sim.control_hz, seed=spec.seed, **options)
    m = run_hand_demo(sim, cached_catalog(catalog_path), spec, policy=policy, env_class=env_class).meta
    return {"policy": contender.policy, "split": split, "object": spec.object, "trial": spec.index, "success": m["success"],
            "hold_force_n": m["hold_force_n"], "hold_slip_mm": m["hold_slip_mm"], "lift_m": m["lift_m"],
            "sim_unstable": bool(m["health"]["unstable"])}  # fmt: skip  (an unstable trial is a failed one)


def baselines() -> list[Contender]:
    """The force-adaptive controller and simulated hand teleop, each with its trial-sampled parameters."""
    return [Contender("force_adaptive", params_from_trial="controller"), Contender("hand_teleop", params_from_trial="teleop")]


def evaluate(
    sim: SimConfig, catalog_path: Path, cfg: HandDemosConfig, seed: int, n_trials: int, splits: tuple[str, ...],
    contenders: list[Contender], workers: int, staging: str | Path,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every (contender, split, trial), in parallel workers; one row per trial. Finished trials are kept
    in `staging` (salted with the code and the checkpoints they load), so an interrupted evaluation resumes."""
    catalog = load_catalog(catalog_path)
    jobs = []
    for split in splits:
        for c, t in plan_trials(cfg, catalog, seed, split, n_trials):
            for contender in contenders:
                spec = t if contender.params_from_trial == "teleop" else c
                jobs.append((sim, str(catalog_path), contender, spec, split))
    modules = {__name__, *(policy_module(HAND_POLICIES, c.policy) for c in contenders)}
    checkpoints = [str(v) for c in contenders for v in c.options.values() if isinstance(v, (str, Path))]
    salt = code_digest(*sorted(modules)) + file_digest(*checkpoints)
    return resumable_map(_trial, jobs, workers, staging, "hand grasp eval", salt)


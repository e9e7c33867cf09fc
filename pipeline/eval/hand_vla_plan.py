"""The trial plan of `hand_vla_eval` (docs/hand_vla_eval.md), fixed before any result it produces.

A trial is a scene (target first, then its clutter companions, all from one split), a simulated
handheld operator and a seed; every compared policy runs the same trials, so the comparisons are
paired. Trial seeds come from the `hand_vla_eval` streams of the project seed, which no training or
collection stream uses (tests/eval/test_hand_vla_plan.py checks the seeds are disjoint).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from pipeline.config import HandVLAEvalConfig, Range
from pipeline.operators.handheld_operator import HandheldOperatorParams
from pipeline.operators.handheld_operator import sample_params as operator_params
from pipeline.seeding import derive_seed, rng
from pipeline.sim.objects import Catalog

PROTOCOLS = ("clutter", "occlusion")
STREAM = "hand_vla_eval"


@dataclass(frozen=True)
class GraspTrial:
    """One paired trial: `objects[0]` is the target; `seed` seeds the scene and the policy's noise."""

    index: int
    protocol: str  # clutter | occlusion
    split: str
    objects: tuple[str, ...]
    seed: int
    operator: HandheldOperatorParams

    @property
    def target(self) -> str:
        return self.objects[0]

    @property
    def scene_seed(self) -> int:
        """The env reset seed (the same derivation as every handheld rollout)."""
        return derive_seed(self.seed, "scene")


def plan_split(
    protocol: str, split: str, n_trials: int, catalog: Catalog, seed: int, n_objects: Range, operator_ranges: Mapping[str, Range],
) -> list[GraspTrial]:  # fmt: skip
    """`n_trials` trials on `split`: targets cycle over the split's objects in a seeded order (each
    object is the target n_trials // n or one more times), companions are drawn from the same split."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)}")
    names = catalog.names(split)
    lo, hi = int(n_objects[0]), int(n_objects[1])
    if len(names) < hi:
        raise ValueError(f"split {split!r} has {len(names)} objects, fewer than the {hi} a clutter scene may hold")
    order = rng(seed, STREAM, protocol, split, "targets").permutation(len(names))
    trials = []
    for i in range(n_trials):
        r = rng(seed, STREAM, protocol, split, i)
        target = names[int(order[i % len(names)])]
        others = [n for n in names if n != target]
        k = int(r.integers(lo, hi + 1)) - 1
        companions = tuple(str(others[j]) for j in r.choice(len(others), size=k, replace=False))
        trials.append(GraspTrial(
            index=i, protocol=protocol, split=split, objects=(target, *companions),
            seed=derive_seed(seed, STREAM, protocol, split, i), operator=operator_params(r, dict(operator_ranges)),
        ))  # fmt: skip
    return trials


def plan_trials(cfg: HandVLAEvalConfig, catalog: Catalog, seed: int, operator_ranges: Mapping[str, Range]) -> dict[str, list[GraspTrial]]:
    """Every trial of the evaluation, by protocol: clutter over each split of `cfg.clutter_trials`,
    occlusion on `cfg.occlusion_split`. `operator_ranges`: the simulated operator the policies were
    trained with (the `operator_*` ranges of hand_demos, which hand_vla_demos shares)."""
    clutter = [t for split, n in cfg.clutter_trials for t in plan_split("clutter", split, n, catalog, seed, cfg.clutter_objects, operator_ranges)]
    occlusion = plan_split("occlusion", cfg.occlusion_split, cfg.occlusion_trials, catalog, seed, cfg.clutter_objects, operator_ranges)
    return {"clutter": clutter, "occlusion": occlusion}


def trial_seeds(trials: Iterable[GraspTrial]) -> set[int]:
    """Every seed a trial hands to the simulator or a policy (its own and its scene's)."""
    return {s for t in trials for s in (t.seed, t.scene_seed)}

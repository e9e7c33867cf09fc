"""Cross-simulator evaluation of hand policies: the same seeded handheld trials in two simulators.

A trial is one of the closed-loop handheld grasp trials of `lstm_hand_eval` (pipeline/eval/hand_grasp.py:
object, simulated operator, scene seed, the force-adaptive controller's sampled parameters), run
through the same rollout code (pipeline/rollout/hand_demo.py) in each simulator given, any DexEnv
class (MuJoCo's DexEnv, pipeline/crosssim's BulletDexEnv). Per policy: success in each simulator with
Wilson 95 % intervals, McNemar's exact test on the paired trials, and the transfer ratio (other
simulator's success / reference's) with a percentile bootstrap over objects (objects resampled with
replacement, all trials of an object kept together). Every number depends on the simulated operator
model; for a vision-free policy only the physics (the contact model) differs between the two runs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.config import HandDemosConfig, SimConfig
from pipeline.eval.hand_grasp import Contender, plan_trials, run_trial
from pipeline.eval.stats import paired_comparison, rate_summary
from pipeline.parallel import map_ordered
from pipeline.rollout.hand_demo import HandDemoSpec
from pipeline.seeding import rng
from pipeline.sim.objects import Catalog

EnvClass = Callable[..., Any]  # a DexEnv class: (SimConfig, Catalog, EnvOptions) -> DexEnv
BOOTSTRAP_SAMPLES = 2000


def select_trials(
    cfg: HandDemosConfig, catalog: Catalog, seed: int, split: str, n_objects: int, trials_per_object: int, plan_size: int,
) -> list[HandDemoSpec]:  # fmt: skip
    """The first `n_objects` objects of `split`'s seeded trial plan (`plan_trials` with `plan_size` trials:
    lstm_hand_eval's own plan when `plan_size` is its trials_per_split), `trials_per_object` trials each, in
    plan order. The plan grows past `plan_size` only when it holds too few trials of those objects."""
    names = catalog.names(split)
    if not names:
        raise ValueError(f"split {split!r} has no objects in the catalog")
    if not 1 <= n_objects <= len(names):
        raise ValueError(f"n_objects must be in 1..{len(names)} (the objects of split {split!r}), got {n_objects}")
    if trials_per_object < 1:
        raise ValueError(f"trials_per_object must be >= 1, got {trials_per_object}")
    size = max(plan_size, (trials_per_object - 1) * len(names) + n_objects)
    chosen: dict[str, list[HandDemoSpec]] = {}
    for spec, _ in plan_trials(cfg, catalog, seed, split, size):
        if spec.object in chosen or len(chosen) < n_objects:
            kept = chosen.setdefault(spec.object, [])
            if len(kept) < trials_per_object:
                kept.append(spec)
    short = {o: len(v) for o, v in chosen.items() if len(v) < trials_per_object}
    if len(chosen) < n_objects or short:
        raise ValueError(f"the {size}-trial plan of {split!r} has {len(chosen)} objects (wanted {n_objects}), trials short: {short}")
    return sorted((s for v in chosen.values() for s in v), key=lambda s: s.index)


def _job(job: tuple[str, EnvClass, SimConfig, str, Contender, HandDemoSpec, str]) -> dict[str, Any]:
    simulator, env_class, sim, catalog_path, contender, spec, split = job
    return {"simulator": simulator} | run_trial(sim, catalog_path, contender, spec, split, env_class=env_class)


def run_crosssim(
    sim: SimConfig, catalog_path: str, trials: Sequence[HandDemoSpec], split: str, contenders: Sequence[Contender],
    simulators: Mapping[str, EnvClass], workers: int,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every (contender, trial, simulator), in `workers` processes: one row per run (`simulator`, `policy`,
    `object`, `trial`, `success`, ...). `simulators`: name -> DexEnv class."""
    if len(simulators) < 2:
        raise ValueError(f"cross-simulator evaluation needs two simulators, got {list(simulators)}")
    for c in contenders:
        if c.params_from_trial not in (None, "controller"):
            raise ValueError(f"contender {c.policy!r}: only the controller's trial parameters are planned here, not {c.params_from_trial!r}")
    jobs = [(name, cls, sim, catalog_path, c, spec, split) for c in contenders for spec in trials for name, cls in simulators.items()]
    return map_ordered(_job, jobs, workers, desc="crosssim eval", unit="trial")


def paired_by_object(rows: Sequence[Mapping[str, Any]], policy: str, reference: str, other: str) -> dict[str, list[tuple[bool, bool]]]:
    """`policy`'s trials as object -> [(success in `reference`, success in `other`)], each trial paired by
    (object, trial). Raises when a trial ran in only one simulator or twice in one."""
    runs: dict[str, dict[tuple[str, int], bool]] = {reference: {}, other: {}}
    for r in rows:
        if r["policy"] != policy or r["simulator"] not in runs:
            continue
        key = (str(r["object"]), int(r["trial"]))
        if key in runs[r["simulator"]]:
            raise ValueError(f"policy {policy!r}: trial {key} appears twice in {r['simulator']}")
        runs[r["simulator"]][key] = bool(r["success"])
    unpaired = sorted(set(runs[reference]) ^ set(runs[other]))
    if unpaired:
        raise ValueError(f"policy {policy!r}: trials not run in both {reference} and {other}: {unpaired[:5]}{' ...' if len(unpaired) > 5 else ''}")
    if not runs[reference]:
        raise ValueError(f"policy {policy!r}: no trials in {reference} and {other}")
    out: dict[str, list[tuple[bool, bool]]] = {}
    for key in sorted(runs[reference]):
        out.setdefault(key[0], []).append((runs[reference][key], runs[other][key]))
    return out


def transfer_ratio(by_object: Mapping[str, Sequence[tuple[bool, bool]]], r: np.random.Generator, samples: int = BOOTSTRAP_SAMPLES,
                   level: float = 0.95) -> dict[str, Any]:  # fmt: skip
    """Other / reference success rate, and its percentile bootstrap interval over objects (objects drawn
    with replacement, each with all its trials). Undefined (None) where the reference has no success; the
    interval is over the resamples where it has some, and `undefined_resamples` counts the others."""
    if samples < 1 or not 0 < level < 1:
        raise ValueError(f"need samples >= 1 and 0 < level < 1, got samples={samples}, level={level}")
    ref = np.array([sum(a for a, _ in v) for v in by_object.values()], dtype=float)
    oth = np.array([sum(b for _, b in v) for v in by_object.values()], dtype=float)
    ratio = float(oth.sum() / ref.sum()) if ref.sum() > 0 else None
    idx = r.integers(0, len(ref), size=(samples, len(ref)))
    ref_b, oth_b = ref[idx].sum(axis=1), oth[idx].sum(axis=1)
    ok = ref_b > 0
    lo = hi = None
    if ok.any():
        lo, hi = np.quantile(oth_b[ok] / ref_b[ok], [(1 - level) / 2, (1 + level) / 2])
        lo, hi = round(float(lo), 4), round(float(hi), 4)
    return {"ratio": None if ratio is None else round(ratio, 4), "ci_low": lo, "ci_high": hi, "level": level,
            "bootstrap_samples": samples, "undefined_resamples": int((~ok).sum()), "objects": len(ref)}  # fmt: skip


def summarise(rows: Sequence[Mapping[str, Any]], reference: str, other: str, seed: int, samples: int = BOOTSTRAP_SAMPLES) -> dict[str, Any]:
    """Per policy: success in each simulator (Wilson 95 %), McNemar on the paired trials, the transfer ratio.
    The bootstrap draws from `rng(seed, "crosssim_eval", "bootstrap", policy)`."""
    out: dict[str, Any] = {}
    for policy in dict.fromkeys(r["policy"] for r in rows):
        by_object = paired_by_object(rows, policy, reference, other)
        pairs = [p for v in by_object.values() for p in v]
        first = {i: a for i, (a, _) in enumerate(pairs)}
        second = {i: b for i, (_, b) in enumerate(pairs)}
        mc = paired_comparison(first, second)
        out[policy] = {
            reference: rate_summary(sum(first.values()), len(pairs)), other: rate_summary(sum(second.values()), len(pairs)),
            "mcnemar": {"pairs": mc["pairs"], f"only_{reference}": mc["only_first"], f"only_{other}": mc["only_second"],
                        "p_value": round(float(mc["p_value"]), 6)},
            "transfer_ratio": transfer_ratio(by_object, rng(seed, "crosssim_eval", "bootstrap", policy), samples),
        }  # fmt: skip
    return out

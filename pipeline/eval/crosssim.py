"""Cross-simulator evaluation of hand policies: the same seeded trials in MuJoCo and in its PyBullet twin.

A trial is one of hand_vla_eval's clutter trials (pipeline/eval/hand_vla_plan.py: the committed plan,
its seeded scenes, simulated operators and seeds), run through the same trial code
(pipeline/eval/hand_vla.run_trial) in each simulator: MuJoCo's DexEnv, the PyBullet twin's
BulletDexEnv and, for a policy that reads cameras, BulletDexEnvMuJoCoImages (Bullet's physics,
MuJoCo's renderer), so a vision policy's transfer can be split into contact and rendering. Per
policy: success in each simulator with Wilson 95 % intervals, McNemar's exact test on the paired
trials, and the transfer ratio (other simulator's success / MuJoCo's) with a percentile bootstrap
over objects (objects resampled with replacement, all trials of an object kept together). Every
number depends on the simulated operator model.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, HandVLAEvalConfig, SimConfig
from pipeline.control.slots import HAND_POLICIES, policy_module
from pipeline.crosssim.env import BulletDexEnv, BulletDexEnvMuJoCoImages
from pipeline.eval.hand_vla import HandContender, checkpoint_files, run_trial
from pipeline.eval.hand_vla_plan import GraspTrial
from pipeline.eval.stats import paired_comparison, rate_summary
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.seeding import rng
from pipeline.sim.env import DexEnv

EnvClass = Callable[..., Any]  # a DexEnv class: (SimConfig, Catalog, EnvOptions) -> DexEnv
BOOTSTRAP_SAMPLES = 2000
REFERENCE = "mujoco"
SIMULATORS: dict[str, EnvClass] = {"mujoco": DexEnv, "pybullet": BulletDexEnv, "pybullet_mujoco_images": BulletDexEnvMuJoCoImages}
VISION_ONLY = ("pybullet_mujoco_images",)  # for a policy that reads no camera this run is the "pybullet" one


def simulators_for(contender: HandContender) -> tuple[str, ...]:
    """The simulators a contender runs in: every one if it reads cameras, else those whose physics differ."""
    return tuple(s for s in SIMULATORS if contender.cameras or s not in VISION_ONLY)


def select_trials(clutter: Sequence[GraspTrial], per_split: Mapping[str, int]) -> list[GraspTrial]:
    """The first `per_split[split]` clutter trials of each split, in plan order (hand_vla_eval's targets
    cycle over a split's objects in a seeded order, so the first n cover n different targets)."""
    out = []
    for split, n in per_split.items():
        have = [t for t in clutter if t.split == split]
        if not 1 <= n <= len(have):
            raise ValueError(f"crosssim_eval.clutter_trials: {split!r} wants {n} trials; hand_vla_eval's plan has {len(have)}")
        out += have[:n]
    return out


def _job(job: tuple[str, SimConfig, str, HandDemosConfig, HandVLAEvalConfig, HandContender, GraspTrial]) -> dict[str, Any]:
    simulator, sim, catalog_path, demos, cfg, contender, trial = job
    return {"simulator": simulator} | run_trial(sim, catalog_path, demos, cfg, contender, trial, env_class=SIMULATORS[simulator])


def run_crosssim(
    sim: SimConfig, catalog_path: str | Path, demos: HandDemosConfig, cfg: HandVLAEvalConfig, trials: Sequence[GraspTrial],
    contenders: Sequence[HandContender], workers: int, staging: str | Path,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every (trial, contender, simulator of the contender), in `workers` processes: one row per run
    (`simulator` and hand_vla_eval's row). Finished runs are kept in `staging`, salted with the code and
    the checkpoints: an interrupted evaluation resumes."""
    names = [c.name for c in contenders]
    if len(set(names)) != len(names):
        raise ValueError(f"contender names must be unique, got {names}")
    jobs = [(s, sim, str(catalog_path), demos, cfg, c, t) for t in trials for c in contenders for s in simulators_for(c)]
    modules = {__name__, "pipeline.eval.hand_vla", "pipeline.crosssim.env", *(policy_module(HAND_POLICIES, c.policy) for c in contenders)}
    checkpoints = [p for c in contenders for v in c.options.values() if isinstance(v, (str, Path)) for p in checkpoint_files(Path(v))]
    salt = code_digest(*sorted(modules)) + file_digest(*checkpoints)
    return resumable_map(_job, jobs, workers, staging, "crosssim eval", salt)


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


def summarise(rows: Sequence[Mapping[str, Any]], seed: int, samples: int = BOOTSTRAP_SAMPLES, reference: str = REFERENCE) -> dict[str, Any]:
    """Per policy: success in each simulator it ran in (Wilson 95 %) and, per other simulator, McNemar on
    the paired trials and the transfer ratio. Bootstraps draw from `rng(seed, "crosssim_eval", "bootstrap",
    policy, simulator)`."""
    out: dict[str, Any] = {}
    for policy in dict.fromkeys(r["policy"] for r in rows):
        ran = list(dict.fromkeys(r["simulator"] for r in rows if r["policy"] == policy))
        if reference not in ran:
            raise ValueError(f"policy {policy!r} has no {reference} runs to compare with")
        entry: dict[str, Any] = {"success": {}, "transfer": {}}
        for other in (s for s in ran if s != reference):
            by_object = paired_by_object(rows, policy, reference, other)
            pairs = [p for v in by_object.values() for p in v]
            first = {i: a for i, (a, _) in enumerate(pairs)}
            second = {i: b for i, (_, b) in enumerate(pairs)}
            mc = paired_comparison(first, second)
            entry["success"].setdefault(reference, rate_summary(sum(first.values()), len(pairs)))
            entry["success"][other] = rate_summary(sum(second.values()), len(pairs))
            entry["transfer"][other] = transfer_ratio(by_object, rng(seed, "crosssim_eval", "bootstrap", policy, other), samples) | {
                "mcnemar": {"pairs": mc["pairs"], f"only_{reference}": mc["only_first"], f"only_{other}": mc["only_second"],
                            "p_value": round(float(mc["p_value"]), 6)},
            }  # fmt: skip
        out[policy] = entry
    return out

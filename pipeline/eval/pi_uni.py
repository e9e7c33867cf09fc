"""The evaluation of pi_uni (docs/pi_uni.md): plans fixed before any result, the trials in parallel, the report.

Plans: `plan_trials` cycles each split's objects in a seeded order, every object equally often (+-1),
each trial with a seed of its own and the target region's side alternating per object; trial seeds come
from this module's streams (`pi_uni_eval`, `pi_uni_select`, `pi_uni_privileged`), which no collection or
training stream uses. Every compared policy runs the same trials (paired): the pi_uni variants, the
privileged-state reference and the scripted expert on the main plan, the variants again under camera
occlusion. Reported: success overall and per split with Wilson 95 % intervals, per object, failure modes,
and McNemar's exact test (Holm-adjusted) for each comparison.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

from pipeline.codegraph import code_digest
from pipeline.config import PiUniEvalConfig, SimConfig
from pipeline.eval.stats import holm, paired_comparison, rate_summary
from pipeline.rollout.arm_hand_policy import PickPlaceTrial, policy_trial, scripted_trial
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.seeding import derive_seed, rng
from pipeline.sim.env import CameraOcclusion
from pipeline.sim.objects import Catalog
from pipeline.teleop.mapping import MappingLimits

EVAL, SELECT, PRIVILEGED_CHECK = "pi_uni_eval", "pi_uni_select", "pi_uni_privileged"  # the plans' seed streams
SCRIPTED, PRIVILEGED = "scripted_expert", "privileged_state"


def plan_trials(catalog: Catalog, plan: Sequence[tuple[str, int]], seed: int, stream: str) -> list[PickPlaceTrial]:
    """`count` trials per (split, count), cycling the split's objects in a seeded order; the k-th visit of an
    object puts the target region on side (-1)^(k + position)."""
    trials: list[PickPlaceTrial] = []
    for split, count in plan:
        names = catalog.names(split)
        order = [names[int(i)] for i in rng(seed, stream, split, "order").permutation(len(names))]
        for k in range(count):
            obj, visit = order[k % len(order)], k // len(order)
            side = 1 if (visit + k % len(order)) % 2 == 0 else -1
            trials.append(PickPlaceTrial(len(trials), split, obj, derive_seed(seed, stream, split, obj, visit), side))
    return trials


def occlusion_schedule(cfg: PiUniEvalConfig) -> tuple[CameraOcclusion, ...]:
    """The occlusion protocol: cfg.occlusion_cameras black from occlusion_delay_s after the grasp starts to the end."""
    return (CameraOcclusion(tuple(cfg.occlusion_cameras), "grasp_start", cfg.occlusion_delay_s, None),)


def _folder_digest(path: str | Path) -> str:
    return file_digest(*sorted(p for p in Path(path).rglob("*") if p.is_file()))


def run_trials(
    sim: SimConfig, catalog_path: str | Path, contenders: Mapping[str, tuple[str, str]], trials: Sequence[PickPlaceTrial], max_time_s: float,
    workers: int, staging: str | Path, desc: str, occlusion: tuple[CameraOcclusion, ...] = (), scripted: tuple[MappingLimits, str] | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every trial by every contender (name -> (kind, path)) and, with `scripted` (limits, copilot path), the
    scripted expert, in parallel, each result kept in `staging` as it finishes (salted with the code and
    the checkpoints); rows carry `policy` and `failure_mode`."""
    salt = code_digest("pipeline.rollout.arm_hand_policy", "pipeline.policies.lerobot_slot", "pipeline.policies.state_policy") + repr(occlusion)
    salt += "".join(_folder_digest(path) for _, path in contenders.values())
    jobs: list[tuple[str, str, str, PickPlaceTrial]] = [(name, kind, str(path), t) for name, (kind, path) in contenders.items() for t in trials]
    limits, copilot = scripted if scripted is not None else (None, "")
    if scripted is not None:
        salt += _folder_digest(copilot) if copilot else ""
        jobs += [(SCRIPTED, SCRIPTED, copilot, t) for t in trials]
    run = partial(_run, sim, str(catalog_path), max_time_s, occlusion, limits)
    rows = resumable_map(run, jobs, workers, staging, desc, salt)
    return [r | {"policy": job[0], "failure_mode": failure_mode(r)} for job, r in zip(jobs, rows, strict=True)]


def _run(sim: SimConfig, catalog_path: str, max_time_s: float, occlusion: tuple[CameraOcclusion, ...], limits: MappingLimits | None,
         job: tuple[str, str, str, PickPlaceTrial]) -> dict[str, Any]:  # fmt: skip
    _, kind, path, trial = job
    if kind == SCRIPTED:
        assert limits is not None
        return scripted_trial(sim, catalog_path, limits, path, max_time_s, trial)
    return policy_trial(sim, catalog_path, kind, path, trial, max_time_s, occlusion)


def failure_mode(row: Mapping[str, Any]) -> str:
    """What a failed trial shows, from its signals: never touched, touched but never grasped, grasped
    but never lifted, lifted but not placed (dropped or carried elsewhere), or unstable physics."""
    if row["success"]:
        return "placed"
    if row["sim_unstable"]:
        return "sim_unstable"
    if row["lifted_ever"]:
        return "lifted, not placed"
    if row["grasped_ever"]:
        return "grasped, never lifted"
    moved = row.get("object_moved_m")
    if moved is None:
        return "never lifted"
    return "pushed, never grasped" if moved > 0.01 else "never reached the object"


def policy_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One policy's success overall and per split (Wilson 95 %), per object and its failure modes."""
    by_split: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    by_object: dict[str, list[bool]] = defaultdict(list)
    for r in rows:
        by_split[r["split"]].append(r)
        by_object[r["object"]].append(bool(r["success"]))
    return {
        "success": rate_summary(sum(r["success"] for r in rows), len(rows)),
        "splits": {s: rate_summary(sum(r["success"] for r in rs), len(rs)) for s, rs in by_split.items()},
        "per_object": {o: f"{sum(v)}/{len(v)}" for o, v in sorted(by_object.items())},
        "failure_modes": dict(Counter(r["failure_mode"] for r in rows).most_common()),
    }


def compare(rows: Sequence[Mapping[str, Any]], pairs: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
    """McNemar's exact test for each (a, b) pair on their shared trials, Holm-adjusted over `pairs`."""
    outcome = {name: {r["index"]: bool(r["success"]) for r in rows if r["policy"] == name} for pair in pairs for name in pair}
    tests = [{"a": a, "b": b, **paired_comparison(outcome[a], outcome[b])} for a, b in pairs if outcome[a] and outcome[b]]
    for t, p in zip(tests, holm([t["p_value"] for t in tests]), strict=True):
        t["p_holm"] = p
    return tests


def summarise(rows: Sequence[Mapping[str, Any]], pairs: Sequence[tuple[str, str]]) -> dict[str, Any]:
    names = list(dict.fromkeys(r["policy"] for r in rows))
    return {"policies": {n: policy_summary([r for r in rows if r["policy"] == n]) for n in names}, "comparisons": compare(rows, pairs)}


def select_checkpoint(
    sim: SimConfig, catalog_path: str | Path, candidates: Mapping[int, str | Path], trials: Sequence[PickPlaceTrial], max_time_s: float,
    workers: int, staging: str | Path,
) -> tuple[int, dict[int, int], list[dict[str, Any]]]:  # fmt: skip
    """The checkpoint (training step -> LeRobot pretrained_model folder) that places most on `trials`
    (ties: the later step), each candidate's placements, and every trial's row."""
    contenders = {f"step_{step:06d}": ("lerobot", str(path)) for step, path in sorted(candidates.items())}
    rows = run_trials(sim, catalog_path, contenders, trials, max_time_s, workers, staging, "checkpoint selection")
    placed = {step: sum(r["success"] for r in rows if r["policy"] == f"step_{step:06d}") for step in sorted(candidates)}
    best = max(placed, key=lambda step: (placed[step], step))
    return best, placed, rows

"""Cross-simulator evaluation of hand policies: the same seeded trials in MuJoCo and in its PyBullet twin.

A trial is one of hand_vla_eval's clutter trials (pipeline/eval/hand_vla_plan.py: the committed plan,
its seeded scenes, simulated operators and seeds), run through the same trial code
(pipeline/eval/hand_vla.run_trial) in each simulator: MuJoCo's DexEnv, the PyBullet twin's
BulletDexEnv and, for a policy that reads cameras, BulletDexEnvMuJoCoImages (Bullet's physics,
MuJoCo's renderer), so a vision policy's transfer can be split into contact and rendering. The
statistics of the runs are pipeline/eval/transfer.py's. Every number depends on the simulated
operator model.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from pipeline.codegraph import code_digest
from pipeline.config import HandDemosConfig, HandVLAEvalConfig, SimConfig
from pipeline.control.slots import HAND_POLICIES, policy_module
from pipeline.crosssim.env import BulletDexEnv, BulletDexEnvMuJoCoImages
from pipeline.errors import DatasetError
from pipeline.eval.hand_vla import HandContender, checkpoint_files, run_trial
from pipeline.eval.hand_vla_plan import GraspTrial
from pipeline.eval.transfer import REFERENCE, reproduced, row_key
from pipeline.rollout.collect import file_digest, resumable_map
from pipeline.sim.env import DexEnv

EnvClass = Callable[..., Any]  # a DexEnv class: (SimConfig, Catalog, EnvOptions) -> DexEnv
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
    reference: Sequence[Mapping[str, Any]] | None = None, rerun: int = 0,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every (trial, contender, simulator of the contender), in `workers` processes: one row per run
    (`simulator` and hand_vla_eval's row). Finished runs are kept in `staging`, salted with the code and
    the checkpoints: an interrupted evaluation resumes.

    `reference`: hand_vla_eval's rows. Its MuJoCo runs are the same trial code on the same trials, so
    only the first `rerun` trials per contender run in MuJoCo here and the others are read from it;
    a re-run row that differs from its reference row in any field is a DatasetError (`reproduced`
    gives the check). Without `reference`, every MuJoCo run is made here."""
    names = [c.name for c in contenders]
    if len(set(names)) != len(names):
        raise ValueError(f"contender names must be unique, got {names}")
    runs = [(s, c, t) for t in trials for c in contenders for s in simulators_for(c)]
    theirs = {row_key(r): r for r in reference or ()}
    read = {}  # run index -> hand_vla_eval's row of that MuJoCo run
    for i, (s, c, t) in enumerate(runs):
        key = (c.name, t.protocol, t.split, t.index)
        if s == REFERENCE and not reran(t.index, rerun) and key in theirs:
            read[i] = {"simulator": s} | dict(theirs[key])
    jobs = [(s, sim, str(catalog_path), demos, cfg, c, t) for i, (s, c, t) in enumerate(runs) if i not in read]
    modules = {__name__, "pipeline.eval.hand_vla", "pipeline.crosssim.env", *(policy_module(HAND_POLICIES, c.policy) for c in contenders)}
    checkpoints = [p for c in contenders for v in c.options.values() if isinstance(v, (str, Path)) for p in checkpoint_files(Path(v))]
    salt = code_digest(*sorted(modules)) + file_digest(*checkpoints)
    made = resumable_map(_job, jobs, workers, staging, "crosssim eval", salt)
    if reference is not None:
        check = reproduced(made, reference)
        if check["differ"]:
            raise DatasetError(f"hand_vla_eval's rows do not reproduce here: {len(check['differ'])} of {check['compared']} re-run MuJoCo runs differ "
                               f"(first: {check['differ'][0]}); re-run hand_vla_eval on this machine (dvc repro -f hand_vla_eval)")  # fmt: skip
    made_rows = iter(made)  # in job order
    return [read[i] if i in read else next(made_rows) for i in range(len(runs))]


def reran(trial_index: int, rerun: int) -> bool:
    """Whether `run_crosssim` runs this trial in MuJoCo when given hand_vla_eval's rows (the first `rerun` of a split)."""
    return trial_index < rerun


"""Closed-loop hand-grasp evaluation in handheld mode: the same simulated operator and the same trials
(seeded once) for every compared hand controller, on training and unseen objects.

Each trial is one hand demonstration episode (pipeline/rollout/hand_demo.py) with the controller
under test in the hand slot. Reports success with Wilson 95% intervals, mean grasp force and slip
during the hold, per controller and split, and a per-object table. Every number depends on the
simulated operator model.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace as dc_replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pipeline.config import HandDemosConfig, SimConfig
from pipeline.eval.stats import rate_summary
from pipeline.rollout.hand_demo import HandDemoSpec, plan_hand_demos, run_hand_demo
from pipeline.seeding import derive_seed
from pipeline.sim.objects import Catalog, load_catalog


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


def _run(args: tuple) -> dict:
    sim, catalog_path, name, factory_key, spec, checkpoint = args
    catalog = _catalog(catalog_path)
    controller = None
    if factory_key == "lstm":
        from pipeline.policies.lstm_hand import LSTMHandController

        controller = _lstm(checkpoint, LSTMHandController)
    demo = run_hand_demo(sim, catalog, spec, controller=controller)
    m = demo.meta
    return {"controller": name, "object": spec.object, "trial": spec.index, "success": m["success"],
            "hold_force_n": m["hold_force_n"], "hold_slip_mm": m["hold_slip_mm"], "lift_m": m["lift_m"]}  # fmt: skip


_CACHE: dict = {}


def _catalog(path: str) -> Catalog:
    if path not in _CACHE:
        _CACHE[path] = load_catalog(path)
    return _CACHE[path]


def _lstm(checkpoint: str, cls):
    key = ("lstm", checkpoint)
    if key not in _CACHE:
        import torch

        torch.set_num_threads(1)  # one worker per core; more threads only contend
        _CACHE[key] = cls.load(checkpoint)
    _CACHE[key].reset()
    return _CACHE[key]


def evaluate(
    sim: SimConfig, catalog_path: Path, cfg: HandDemosConfig, seed: int, n_trials: int, splits: tuple[str, ...],
    lstm_checkpoint: Path | None, workers: int,
) -> dict:
    """Run every (controller, split, trial); controllers: force_adaptive, hand_teleop and (with a
    checkpoint) lstm. Returns the metrics report (summary + per-object + per-trial rows)."""
    catalog = load_catalog(catalog_path)
    jobs = []
    for split in splits:
        for c, t in plan_trials(cfg, catalog, seed, split, n_trials):
            jobs.append((sim, str(catalog_path), "force_adaptive", "spec", c, None, split))
            jobs.append((sim, str(catalog_path), "hand_teleop", "spec", t, None, split))
            if lstm_checkpoint is not None:
                jobs.append((sim, str(catalog_path), "lstm", "lstm", c, str(lstm_checkpoint), split))
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        rows = list(tqdm(pool.map(_run, [j[:6] for j in jobs], chunksize=2), total=len(jobs), desc="hand grasp eval", unit="trial"))
    for row, job in zip(rows, jobs):
        row["split"] = job[6]
    return summarise(rows)


def summarise(rows: list[dict]) -> dict:
    summary: dict[str, dict] = {}
    per_object: dict[str, dict] = {}
    for row in rows:
        key = f"{row['controller']}/{row['split']}"
        summary.setdefault(key, []).append(row)
        per_object.setdefault(row["object"], {}).setdefault(row["controller"], []).append(row["success"])
    out = {}
    for key, rs in sorted(summary.items()):
        held = [r for r in rs if r["success"]]
        out[key] = rate_summary(len(held), len(rs)) | {
            "mean_grasp_force_n": round(float(np.mean([r["hold_force_n"] for r in held])), 3) if held else None,
            "median_slip_mm": round(float(np.median([r["hold_slip_mm"] for r in held])), 3) if held else None,
        }
    table = {o: {c: f"{sum(v)}/{len(v)}" for c, v in sorted(cs.items())} for o, cs in sorted(per_object.items())}
    return {"summary": out, "per_object": table, "trials": rows,
            "note": "handheld mode with the simulated operator model; every figure depends on that model"}  # fmt: skip


def plot(report: dict, path: Path) -> None:
    """Bar chart of success rate per controller and split with Wilson 95% intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(report["summary"])
    rates = [report["summary"][k]["rate"] for k in keys]
    lo = [r - report["summary"][k]["ci95_low"] for r, k in zip(rates, keys)]
    hi = [report["summary"][k]["ci95_high"] - r for r, k in zip(rates, keys)]
    fig, ax = plt.subplots(figsize=(1.3 * len(keys) + 2, 3.5))
    colours = {"force_adaptive": "#4c72b0", "hand_teleop": "#dd8452", "lstm": "#55a868"}
    ax.bar(range(len(keys)), rates, yerr=[lo, hi], capsize=4, color=[colours.get(k.split("/")[0], "grey") for k in keys])
    ax.set_xticks(range(len(keys)), [k.replace("/", "\n") for k in keys], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("grasp success (95% CI)")
    ax.set_title("Handheld grasp, simulated operator")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)

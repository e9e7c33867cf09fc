"""Stage `teleop_demo`: the simulated VR operator picks and places every arm_train object in arm mode,
`repeats` times, with shared autonomy (the force-adaptive controller as hand copilot) and with full
teleoperation (the operator also drives the fingers), recording every session to MCAP.

Outputs: the MCAP session logs (data/teleop_demo/logs), one LeRobot v3 dataset per variant
(data/teleop_demo/<variant>), and reports/teleop_demo/metrics.json with both success rates, the
operator-time model's trajectories/hour/person and workload (a simulated operator model, not
people), and a check that every converted log reproduces the recorder's own 30 Hz frames.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.mcap_convert import session_frames
from pipeline.data.schema import arm_hand_schema_for
from pipeline.data.validate import validate_dataset
from pipeline.errors import DatasetError
from pipeline.eval.stats import rate_summary
from pipeline.rollout.collect import code_digest, collect
from pipeline.rollout.pick_place import VARIANT_LABELS, PickPlaceSpec, plan_pick_place, run_pick_place, task_text
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import load_catalog
from pipeline.teleop.workload import Attempt, compare
from stages._common import out, parse, workers
from stages.objects import CATALOG

ROOT = "data/teleop_demo"
STAGING = "data/staging/teleop_demo"
METRICS = "reports/teleop_demo/metrics.json"
PLOT = "reports/teleop_demo/success.png"
DATASET_NAMES = {"shared": "shared_autonomy", "full": "full_teleop"}
SOURCES = {"shared": "copilot", "full": "teleop"}


def _log(index: int) -> Path:
    return Path(STAGING) / "logs" / f"session_{index:06d}.mcap"


def run_episode(sim, limits, max_time_s: float, render: bool, spec: PickPlaceSpec) -> tuple[EpisodeMeta, dict]:
    log = _log(spec.index)
    log.parent.mkdir(parents=True, exist_ok=True)
    result = run_pick_place(sim, load_catalog(CATALOG), spec, limits, max_time_s, log_path=log, render=render)
    m = result.meta
    meta = EpisodeMeta(
        index=spec.index, source=SOURCES[spec.variant], task=task_text(spec.object),
        object_name=spec.object, seed=spec.seed, success=m["success"], signals=m["signals"],
        params={k: m[k] for k in ("duration_s", "attempts", "gave_up", "active_s", "dof", "stale_samples", "anchors")}
        | {"variant": spec.variant, "repeat": spec.repeat, "log": log.name, "operator": spec.operator.as_dict(),
           "controller": spec.controller.as_dict(), "hand_teleop": spec.hand_teleop.as_dict()},
    )  # fmt: skip
    return meta, result.frames


def _roundtrip(store: EpisodeStore, schema, fps: float) -> dict:
    """Convert every staged session log back to 30 Hz frames; they must equal the recorder's own."""
    checked, identical, bad = 0, 0, []
    for index in store.done_indices():
        staged = store.load(index).frames
        converted, _ = session_frames(_log(index), schema, fps=fps, sync="previous")
        checked += 1
        same = set(staged) == set(converted) and all(np.array_equal(staged[k], converted[k]) for k in staged)
        identical += same
        if not same:
            bad.append(index)
    if bad:
        raise DatasetError(f"{STAGING}: the MCAP logs of episodes {bad[:10]} do not convert back to the recorded frames")
    return {"checked": checked, "identical": identical, "sync": "previous"}


def _publish(job: tuple) -> dict:
    """Write and validate one variant's LeRobot dataset, then check its logs convert back exactly."""
    variant, schema, fps, card = job
    store = EpisodeStore(Path(STAGING) / variant, schema)
    name = DATASET_NAMES[variant]
    write_lerobot_dataset(
        store, f"{ROOT}/{name}", f"dexcopilot/teleop_demo_{name}", schema, fps=fps,
        card_info={"description": __doc__.strip(), "variant": VARIANT_LABELS[variant], "params": card,
                   "note": "the operator is a simulated VR operator model (pipeline/teleop/vr_operator.py), not a person"},
        progress=False,
    )  # fmt: skip
    validate_dataset(f"{ROOT}/{name}", f"dexcopilot/teleop_demo_{name}", schema, fps=fps)
    return _roundtrip(store, schema, fps)


def _variant_report(metas: list[EpisodeMeta]) -> dict:
    by_object: dict[str, list[int]] = {}
    for m in metas:
        by_object.setdefault(m.object_name, [0, 0])
        by_object[m.object_name][0] += int(m.success)
        by_object[m.object_name][1] += 1
    p = [m.params for m in metas]
    return {
        "success": rate_summary(sum(m.success for m in metas), len(metas)),
        "mean_duration_s": round(float(np.mean([x["duration_s"] for x in p])), 3),
        "mean_attempts": round(float(np.mean([x["attempts"] for x in p])), 3),
        "gave_up": int(sum(x["gave_up"] for x in p)),
        "active_fraction": round(float(np.sum([x["active_s"] for x in p]) / np.sum([x["duration_s"] for x in p])), 4),
        "commanded_dof": int(p[0]["dof"]),
        "by_object": {k: f"{s}/{n}" for k, (s, n) in sorted(by_object.items())},
    }


def _attempts(metas: list[EpisodeMeta]) -> list[Attempt]:
    return [Attempt(duration_s=m.params["duration_s"], success=m.success, active_s=min(m.params["active_s"], m.params["duration_s"]), dof=m.params["dof"]) for m in metas]


def _plot(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variants = list(report["variants"])
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    rates = [report["variants"][v]["success"] for v in variants]
    labels = [VARIANT_LABELS[v] for v in variants]
    axes[0].bar(labels, [r["rate"] for r in rates], yerr=[[r["rate"] - r["ci95_low"] for r in rates], [r["ci95_high"] - r["rate"] for r in rates]], color=["tab:green", "tab:orange"][: len(rates)], capsize=6)
    axes[0].axhline(0.8, color="grey", ls="--", lw=1, label="80 % target")
    axes[0].set_ylim(0, 1.05)
    axes[0].set_ylabel("pick-and-place success")
    axes[0].legend(loc="lower right", fontsize=8)
    if "operator_time" in report:
        ot = report["operator_time"]
        tph = [ot[v]["trajectories_per_hour"] for v in variants]
        axes[1].bar(labels, tph, color=["tab:green", "tab:orange"][: len(tph)])
        axes[1].set_ylabel("trajectories / hour / person")
        axes[1].set_title("simulated operator model", fontsize=9)
    for ax in axes:
        ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    _, params = parse(__doc__)
    started = time.time()
    cfg = params.teleop_demo
    catalog = load_catalog(CATALOG)
    specs = plan_pick_place(cfg, params.hand_demos, catalog, params.seed)
    sim = params.sim
    cameras = sim.cameras if cfg.render else ()
    schema = arm_hand_schema_for(hand_spec(sim.hand), cameras, (sim.image_height, sim.image_width))
    salt = code_digest("pipeline/sim", "pipeline/control", "pipeline/teleop", "pipeline/rollout") + json.dumps(cfg.render)
    run = partial(run_episode, sim, params.teleop.limits(), cfg.max_time_s, cfg.render)
    report: dict = {"variants": {}, "collection": {}, "mcap_roundtrip": {}}
    metas_by_variant: dict[str, list[EpisodeMeta]] = {}
    logs = Path(ROOT) / "logs"
    shutil.rmtree(ROOT, ignore_errors=True)
    logs.mkdir(parents=True)
    for variant in cfg.variants:
        mine = [s for s in specs if s.variant == variant]
        store = EpisodeStore(Path(STAGING) / variant, schema)
        report["collection"][variant] = collect(store, mine, run, workers(cfg.workers), f"teleop demo ({VARIANT_LABELS[variant]})", salt)
    card = {"seed": params.seed, "teleop_demo": cfg.__dict__, "teleop": params.teleop.__dict__, "sim": sim.__dict__}
    jobs = [(variant, schema, int(sim.control_hz), card) for variant in cfg.variants]
    with ProcessPoolExecutor(max_workers=min(len(jobs), workers(cfg.workers)), mp_context=get_context("spawn")) as pool:
        for variant, roundtrip in zip(cfg.variants, pool.map(_publish, jobs)):  # one variant per core
            report["mcap_roundtrip"][variant] = roundtrip
    for variant in cfg.variants:
        store = EpisodeStore(Path(STAGING) / variant, schema)
        for index in store.done_indices():  # the logs travel with the datasets (hard links: no copy)
            os.link(_log(index), logs / f"{variant}_{index:06d}.mcap")
        metas_by_variant[variant] = [store.meta(i) for i in store.done_indices()]
        report["variants"][variant] = _variant_report(metas_by_variant[variant])
    if set(metas_by_variant) == {"shared", "full"}:
        c = compare(_attempts(metas_by_variant["shared"]), _attempts(metas_by_variant["full"]), params.operator_model, cfg.session_hours, params.seed)
        report["operator_time"] = {
            "source": c["source"],
            "ratio_shared_over_full": c["ratio_trajectories_per_hour"],
            **{v: {k: c[v][k] for k in ("trajectories_per_hour", "mean_time_per_trajectory_s", "time_split_s", "fatigue_end", "workload")} for v in ("shared", "full")},
            "paper": {"shared": 110, "full": 90, "unit": "trajectories/hour/person, measured on people"},
        }  # fmt: skip
    report["log_bytes"] = int(sum(f.stat().st_size for f in logs.glob("*.mcap")))
    report["wall_time_s"] = round(time.time() - started, 1)
    report["note"] = "operator = simulated VR operator model; success = object at rest inside the target region, hand let go"
    out(METRICS).write_text(json.dumps(report, indent=2) + "\n")
    _plot(report, out(PLOT))
    print(json.dumps({k: report[k] for k in ("variants", "operator_time") if k in report}, indent=1)[:3000])


if __name__ == "__main__":
    main()

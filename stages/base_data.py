"""Stage `base_data`: the base model's pretraining corpus, made by scripted experts in simulation, one
LeRobot dataset per embodiment under data/base_data/ (`handheld_<hand>`: wrist camera, approach
recorded; `arm_<hand>`: pick-and-place, three cameras), for every hand of `base_data.hands`.

Objects are hand_train and procedural shapes outside the catalog (data/base_data/objects.parquet),
never arm_train or unseen. Episodes are staged in data/staging/base_data as they finish: a rerun
resumes. Writes reports/base_data/ (report.json: success per embodiment, object set and placement,
every episode; metrics.json: the headline). Every operator is a simulated model.
"""

from __future__ import annotations

import json
from dataclasses import asdict

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.eval.stats import rate_summary
from pipeline.parallel import worker_count
from pipeline.paths import BASE_DATA_REPORTS
from pipeline.reports.collection import rejected_summary
from pipeline.reports.success import success_rates
from pipeline.rollout.base_data import collect_base_data
from stages._common import parse

NOTE = ("scripted experts: the simulated handheld and VR operators (models of people, not people) with the force-adaptive "
        "controller; handheld success = grasped, lifted >= 8 cm and held; arm success = placed in the target region; physics stable")  # fmt: skip
HEADLINE = ("episodes",)  # the rest (frames, success per embodiment): report.json


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.base_data
    card = {"description": __doc__.strip(), "params": {"seed": params.seed, "base_data": asdict(cfg), "sim": asdict(params.sim)}, "note": NOTE}
    run = collect_base_data(params, card, worker_count(cfg.workers))
    rows = [r | {"embodiment": e} for e, rs in run.episodes.items() for r in rs]
    report = {
        "episodes": sum(d["episodes"] for d in run.datasets.values()), "frames": sum(d["frames"] for d in run.datasets.values()),
        "attempts": len(rows), "success_rate": rate_summary(sum(r["success"] for r in rows), len(rows)),
        "embodiments": {e: {"episodes": d["episodes"], "frames": d["frames"], "attempts": len(run.episodes[e]),
                            "collection": run.collection[e], "rejected": rejected_summary(run.rejected[e])} for e, d in run.datasets.items()},
        "success_by_embodiment": success_rates(rows, lambda r: r["embodiment"]),
        "success_by_objects": success_rates(rows, lambda r: f"{r['embodiment']}/{'procedural' if r['procedural'] else 'hand_train'}"),
        "success_by_placement": success_rates([r for r in rows if r["placement"]], lambda r: f"{r['embodiment']}/{r['placement']}"),
        "episode_rows": rows, "note": NOTE, "wall_time_s": wall_time_s(),
    }  # fmt: skip
    write_report(report, BASE_DATA_REPORTS.report, BASE_DATA_REPORTS.metrics, HEADLINE)
    print(json.dumps({k: report[k] for k in ("episodes", "frames", "attempts", "success_by_embodiment")}, indent=1))


if __name__ == "__main__":
    exit_on_error(main)

"""Stage `hand_demos`: force-adaptive controller + simulated hand-teleop grasp demos in handheld mode,
as the LeRobot dataset data/hand_demos (paper: 68 + 150 episodes over 60 objects).

Episodes are staged in data/staging/hand_demos as they finish (kept across interruptions: a rerun
resumes), then written as one LeRobot v3 dataset and validated before the stage ends.
"""

from __future__ import annotations

import json
import time
from functools import partial

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.schema import hand_demos_schema_for
from pipeline.data.validate import validate_dataset
from pipeline.eval.stats import rate_summary
from pipeline.rollout.collect import code_digest, collect
from pipeline.rollout.hand_demo import HandDemoSpec, plan_hand_demos, run_hand_demo
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import load_catalog
from stages._common import out, parse, workers
from stages.objects import CATALOG

DATASET = "data/hand_demos"
REPO_ID = "dexcopilot/hand_demos"
STAGING = "data/staging/hand_demos"
METRICS = "reports/hand_demos/metrics.json"


def run_episode(sim, spec: HandDemoSpec) -> tuple[EpisodeMeta, dict]:
    demo = run_hand_demo(sim, load_catalog(CATALOG), spec)
    m = demo.meta
    meta = EpisodeMeta(
        index=spec.index, source=spec.source, task=m["task"], object_name=spec.object, seed=spec.seed,
        success=m["success"], signals={k: m[k] for k in ("lift_m", "hold_force_n", "hold_slip_mm")},
        params={"operator": m["operator"], "controller": m["controller"]},
    )  # fmt: skip
    return meta, demo.frames


def main() -> None:
    _, params = parse(__doc__)
    started = time.time()
    catalog = load_catalog(CATALOG)
    specs = plan_hand_demos(params.hand_demos, catalog, params.seed)
    schema = hand_demos_schema_for(hand_spec(params.sim.hand))
    store = EpisodeStore(STAGING, schema)
    salt = code_digest("pipeline/sim", "pipeline/control", "pipeline/teleop", "pipeline/rollout")
    counts = collect(store, specs, partial(run_episode, params.sim), workers(params.hand_demos.workers), "hand demos", salt)
    write_lerobot_dataset(
        store, DATASET, REPO_ID, schema, fps=int(params.sim.control_hz),
        card_info={"description": __doc__.strip(), "params": {"seed": params.seed, "hand_demos": params.hand_demos.__dict__, "sim": params.sim.__dict__},
                   "note": "teleop episodes come from a simulated hand-teleoperation operator model"},
    )  # fmt: skip
    summary = validate_dataset(DATASET, REPO_ID, schema, fps=int(params.sim.control_hz))
    metas = [store.meta(i) for i in store.done_indices()]
    by_source = {}
    for source in ("controller", "teleop"):
        ms = [m for m in metas if m.source == source]
        by_source[source] = rate_summary(sum(m.success for m in ms), len(ms))
    report = {
        "episodes": len(metas),
        "frames": summary.get("frames"),
        "success_by_source": by_source,
        "objects": len({m.object_name for m in metas}),
        "collection": counts,
        "wall_time_s": round(time.time() - started, 1),
        "note": "success = grasped and lifted >= 8 cm at the end of the hold; operators are simulated models",
    }
    out(METRICS).write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report))


if __name__ == "__main__":
    main()

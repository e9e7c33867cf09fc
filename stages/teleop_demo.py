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

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.paths import TELEOP_DEMO, TELEOP_DEMO_PLOT
from pipeline.reports.teleop_demo import plot, report
from pipeline.rollout.teleop_demo import collect_teleop_demo
from stages._common import parse

HEADLINE = ("variants.shared.success.rate", "variants.full.success.rate", "operator_time.ratio_shared_over_full")  # traj/h: the summary's


def main() -> None:
    _, params = parse(__doc__)
    cfg = params.teleop_demo
    run = collect_teleop_demo(params, worker_count(cfg.workers))
    metrics = report(run, params.operator_model, cfg.session_hours, params.seed)
    metrics["wall_time_s"] = wall_time_s()
    write_report(metrics, TELEOP_DEMO.report, TELEOP_DEMO.metrics, HEADLINE if "operator_time" in metrics else HEADLINE[:2])
    plot(metrics, TELEOP_DEMO_PLOT)
    print(json.dumps({k: metrics[k] for k in ("variants", "operator_time") if k in metrics}, indent=1)[:3000])


if __name__ == "__main__":
    exit_on_error(main)

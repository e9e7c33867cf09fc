"""Stage `sa_demos`: shared autonomy as the paper ran it. The simulated VR operator drives the UR3e
over every arm_train object while DexGrasp-VLA (models/hand_vla/<sa_demos.copilot_variant>) drives the
hand from the wrist camera and touch, until each object has its successful sessions (paper: 100 over
20 objects); the same operator also does full teleoperation of the same objects, as many kept.

Outputs: data/sa_demos/{shared_autonomy,full_teleop} (LeRobot v3: three cameras, language, arm and hand
state, tactile, actions, the commanded hand pose, provenance at 30 Hz; successful sessions), their MCAP
logs (data/sa_demos/logs, each checked to convert back to its frames), and reports/sa_demos/: every
attempt, failure causes, the copilot's grasps, the replay gate (the kept sessions replayed open loop in
joint_abs and in pi_uni.action_space) and both variants' trajectories/hour/person from the operator
time model. Every figure comes from the simulated operator model, not from people.
"""

from __future__ import annotations

import json

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.parallel import worker_count
from pipeline.paths import SA_DEMOS, SA_DEMOS_PLOT
from pipeline.reports.sa_demos import plot, report
from pipeline.rollout.sa_demos import collect_sa_demos, replay_gate
from stages._common import parse

HEADLINE = ("attempts.shared.kept", "attempts.shared.success.rate", "replay_gate.ee_delta.rate", "operator_time.ratio_shared_over_full")


def main() -> None:
    _, params = parse(__doc__)
    cfg, workers = params.sa_demos, worker_count(params.sa_demos.workers)
    run, rows = collect_sa_demos(params, workers)
    replay = replay_gate(params, tuple(dict.fromkeys(("joint_abs", params.pi_uni.action_space))), workers)
    metrics = report(run, rows, replay, params.operator_model, cfg.session_hours, params.seed, cfg.successes_per_object)
    metrics["wall_time_s"] = wall_time_s()
    write_report(metrics, SA_DEMOS.report, SA_DEMOS.metrics, [k for k in HEADLINE if _has(metrics, k)])
    plot(metrics, SA_DEMOS_PLOT)
    print(json.dumps({k: metrics[k] for k in ("attempts", "replay_gate")}, default=str)[:3000])


def _has(report: dict, key: str) -> bool:
    node = report
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


if __name__ == "__main__":
    exit_on_error(main)

"""Where every stage's artifacts live, relative to the repository root: one home for each path.

Stages read their inputs and write their outputs through these names, so no stage imports another,
and `dvc.yaml` lists the same paths (tests/test_dvc_deps.py checks both agree).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DatasetPaths:
    """A LeRobot dataset a stage writes: its folder, its repo id, and where its episodes are staged."""

    root: str
    repo_id: str
    staging: str


# objects
CATALOG = "data/objects/catalog.parquet"
OBJECTS_SUMMARY = "reports/objects/summary.json"

# grasp_check
GRASP_CHECK_REPORT = "reports/sim/grasp_check.json"

# hand_demos
HAND_DEMOS = DatasetPaths("data/hand_demos", "dexcopilot/hand_demos", "data/staging/hand_demos")
HAND_DEMOS_METRICS = "reports/hand_demos/metrics.json"

# tactile_ae
TACTILE_AE_MODEL = "models/tactile_ae/encoder.pt"
TACTILE_AE_METRICS = "reports/tactile_ae/metrics.json"
TACTILE_AE_CURVE = "reports/tactile_ae/curve.csv"

# lstm_hand, lstm_hand_eval
LSTM_HAND_MODEL = "models/lstm_hand/policy.pt"
LSTM_HAND_TRAIN_METRICS = "reports/lstm_hand/train_metrics.json"
LSTM_HAND_CURVE = "reports/lstm_hand/curve.csv"
LSTM_HAND_EVAL_METRICS = "reports/lstm_hand/metrics.json"
LSTM_HAND_EVAL_PLOT = "reports/lstm_hand/success.png"

# teleop_demo: one dataset per variant, the session logs beside them
TELEOP_DEMO_ROOT = "data/teleop_demo"
TELEOP_DEMO_LOGS = "data/teleop_demo/logs"
TELEOP_DEMO_STAGING = "data/staging/teleop_demo"
TELEOP_DEMO_METRICS = "reports/teleop_demo/metrics.json"
TELEOP_DEMO_PLOT = "reports/teleop_demo/success.png"
TELEOP_DEMO_DATASET_NAMES = {"shared": "shared_autonomy", "full": "full_teleop"}


def teleop_demo_dataset(variant: str) -> DatasetPaths:
    """The `teleop_demo` dataset of one variant (`shared` autonomy or `full` teleoperation)."""
    name = TELEOP_DEMO_DATASET_NAMES[variant]
    return DatasetPaths(f"{TELEOP_DEMO_ROOT}/{name}", f"dexcopilot/teleop_demo_{name}", f"{TELEOP_DEMO_STAGING}/{variant}")


# benchmarks
BENCH_SIM = "reports/bench/sim.json"
BENCH_TELEOP = "reports/bench/teleop.json"
BENCH_POLICY = "reports/bench/policy.json"

"""Where every stage's artifacts live, relative to the repository root: one home for each path.

Stages read their inputs and write their outputs through these names, so no stage imports another,
and `dvc.yaml` lists the same paths (tests/test_dvc_deps.py checks both agree). Each stage writes a
full `report.json` (tables, per-object counts, trials, notes: a DVC output kept in git) and a small
`metrics.json` of its headline figures (the DVC metrics that `dvc exp show` lists).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class DatasetPaths:
    """A LeRobot dataset a stage writes: its folder, its repo id, and where its episodes are staged."""

    root: str
    repo_id: str
    staging: str


@dataclass(frozen=True)
class ReportPaths:
    """A stage's full report and its headline metrics."""

    report: str
    metrics: str


def stage_reports(stage: str) -> ReportPaths:
    return ReportPaths(f"reports/{stage}/report.json", f"reports/{stage}/metrics.json")


def bench_reports(name: str) -> ReportPaths:
    return ReportPaths(f"reports/bench/{name}.json", f"reports/bench/{name}.metrics.json")


# objects
CATALOG = "data/objects/catalog.parquet"
OBJECTS = stage_reports("objects")

# grasp_check
GRASP_CHECK = stage_reports("grasp_check")
GRASP_CHECK_STAGING = "data/staging/grasp_check"  # finished trials, so an interrupted check resumes

# hand_demos
HAND_DEMOS = DatasetPaths("data/hand_demos", "dexcopilot/hand_demos", "data/staging/hand_demos")
HAND_DEMOS_REPORTS = stage_reports("hand_demos")

# tactile_ae
TACTILE_AE_MODEL = "models/tactile_ae/encoder.pt"
TACTILE_AE = stage_reports("tactile_ae")
TACTILE_AE_CURVE = "reports/tactile_ae/curve.csv"

# lstm_hand, lstm_hand_eval
LSTM_HAND_MODEL = "models/lstm_hand/policy.pt"
LSTM_HAND = stage_reports("lstm_hand")
LSTM_HAND_CURVE = "reports/lstm_hand/curve.csv"
LSTM_HAND_EVAL = stage_reports("lstm_hand_eval")
LSTM_HAND_EVAL_PLOT = "reports/lstm_hand_eval/success.png"
LSTM_HAND_EVAL_STAGING = "data/staging/lstm_hand_eval"

# hand_vla_demos: the LSTM expert grasps in clutter, approach included (wrist camera, language, tactile)
HAND_VLA_DEMOS = DatasetPaths("data/hand_vla_demos", "dexcopilot/hand_vla_demos", "data/staging/hand_vla_demos")
HAND_VLA_DEMOS_REPORTS = stage_reports("hand_vla_demos")

# hand_vla_features: hand_vla_demos plus observation.tactile.latent from models/tactile_ae (derived dataset)
HAND_VLA_FEATURES = DatasetPaths("data/hand_vla_features", "dexcopilot/hand_vla_features", "data/staging/hand_vla_features")
HAND_VLA_FEATURES_REPORTS = stage_reports("hand_vla_features")

# base_data: the base model's pretraining corpus, one LeRobot dataset per embodiment (<mode>_<hand>)
BASE_DATA = "data/base_data"
BASE_OBJECTS = "data/base_data/objects.parquet"  # hand_train and the procedural shapes the corpus uses
BASE_DATA_REPORTS = stage_reports("base_data")
BASE_DATA_STAGING = "data/staging/base_data"


def base_embodiment(mode: str, hand: str) -> str:
    """`handheld` / `arm` and a hand -> the embodiment's name, e.g. `arm_xhand`."""
    return f"{mode}_{hand}"


def base_embodiments(cfg: Any) -> list[str]:
    """The embodiments a `BaseDataConfig` collects, in plan order: per hand, handheld then arm (if it has episodes)."""
    return [base_embodiment(m, h) for h, a, b in zip(cfg.hands, cfg.handheld_episodes, cfg.arm_episodes, strict=True)
            for m, n in (("handheld", a), ("arm", b)) if n]  # fmt: skip


def base_data_datasets(cfg: Any) -> list[tuple[str, str]]:
    """(root, repo_id) of every embodiment's dataset of a `BaseDataConfig`: what the base model trains on."""
    return [(base_data_dataset(e).root, base_data_dataset(e).repo_id) for e in base_embodiments(cfg)]


def base_data_dataset(embodiment: str) -> DatasetPaths:
    """One embodiment's dataset of base_data, e.g. `handheld_xhand`, `arm_coupled6`."""
    return DatasetPaths(f"{BASE_DATA}/{embodiment}", f"dexcopilot/base_data_{embodiment}", f"{BASE_DATA_STAGING}/{embodiment}")


# base_model: DexVLA pretrained on every base_data embodiment (the pi0 stand-in every SFT starts from)
BASE_MODEL = "models/base_model"
BASE_MODEL_PRETRAINED = "models/base_model/pretrained_model"
BASE_MODEL_REPORTS = stage_reports("base_model")
BASE_MODEL_CURVE = "reports/base_model/curve.csv"

# hand_vla (one model per variant: a DVC foreach), hand_vla_eval (its report is reports/hand_vla/)
HAND_VLA_MODELS = "models/hand_vla"
HAND_VLA_EVAL = stage_reports("hand_vla")
HAND_VLA_EVAL_PLOT = "reports/hand_vla/success.png"
HAND_VLA_EVAL_STAGING = "data/staging/hand_vla_eval"

# crosssim_eval: hand policies in MuJoCo and its PyBullet twin on hand_vla_eval's clutter trials
CROSSSIM_EVAL = stage_reports("crosssim_eval")
CROSSSIM_EVAL_PLOT = "reports/crosssim_eval/transfer.png"
CROSSSIM_EVAL_STAGING = "data/staging/crosssim_eval"


def hand_vla_model(variant: str) -> str:
    """A DexGrasp-VLA variant's training folder (checkpoints, curve); its policy is `pretrained_model/` in it."""
    return f"{HAND_VLA_MODELS}/{variant}"


def hand_vla_pretrained(variant: str) -> str:
    return f"{hand_vla_model(variant)}/pretrained_model"


def hand_vla_train_reports(variant: str) -> ReportPaths:
    return stage_reports(f"hand_vla/train/{variant}")


def hand_vla_train_curve(variant: str) -> str:
    return f"reports/hand_vla/train/{variant}/curve.csv"


# teleop_demo: one dataset per variant, the session logs beside them
TELEOP_DEMO_ROOT = "data/teleop_demo"
TELEOP_DEMO_LOGS = "data/teleop_demo/logs"
TELEOP_DEMO_STAGING = "data/staging/teleop_demo"
TELEOP_DEMO = stage_reports("teleop_demo")
TELEOP_DEMO_PLOT = "reports/teleop_demo/success.png"
TELEOP_DEMO_DATASET_NAMES = {"shared": "shared_autonomy", "full": "full_teleop"}


def teleop_demo_dataset(variant: str) -> DatasetPaths:
    """The `teleop_demo` dataset of one variant (`shared` autonomy or `full` teleoperation)."""
    name = TELEOP_DEMO_DATASET_NAMES[variant]
    return DatasetPaths(f"{TELEOP_DEMO_ROOT}/{name}", f"dexcopilot/teleop_demo_{name}", f"{TELEOP_DEMO_STAGING}/{variant}")


# sa_demos: shared autonomy with the DexGrasp-VLA copilot and full teleoperation, the session logs beside them
SA_DEMOS_ROOT = "data/sa_demos"
SA_DEMOS_LOGS = "data/sa_demos/logs"
SA_DEMOS_STAGING = "data/staging/sa_demos"
SA_DEMOS = stage_reports("sa_demos")
SA_DEMOS_PLOT = "reports/sa_demos/success.png"


def sa_demos_dataset(variant: str) -> DatasetPaths:
    """The `sa_demos` dataset of one variant (`shared` autonomy or `full` teleoperation)."""
    name = TELEOP_DEMO_DATASET_NAMES[variant]
    return DatasetPaths(f"{SA_DEMOS_ROOT}/{name}", f"dexcopilot/sa_demos_{name}", f"{SA_DEMOS_STAGING}/{variant}")


# pi_uni_data: sa_demos' shared-autonomy sessions with the arm's action in pi_uni.action_space and the tactile latents
PI_UNI_DATA = DatasetPaths("data/pi_uni_data", "dexcopilot/pi_uni_data", "data/staging/pi_uni_data")
PI_UNI_DATA_REPORTS = stage_reports("pi_uni_data")

# pi_uni (one model per variant: a DVC foreach), its privileged-state reference, pi_uni_eval
PI_UNI_MODELS = "models/pi_uni"
PI_UNI_PRIVILEGED_MODEL = "models/pi_uni_privileged"
PI_UNI_PRIVILEGED = stage_reports("pi_uni_privileged")
PI_UNI_PRIVILEGED_STAGING = "data/staging/pi_uni_privileged"
PI_UNI_EVAL = stage_reports("pi_uni")
PI_UNI_EVAL_PLOT = "reports/pi_uni/success.png"
PI_UNI_EVAL_STAGING = "data/staging/pi_uni_eval"


def pi_uni_model(variant: str) -> str:
    """A pi_uni variant's training folder (checkpoints, curve, the selection); its policy is `pretrained_model/` in it."""
    return f"{PI_UNI_MODELS}/{variant}"


def pi_uni_pretrained(variant: str) -> str:
    return f"{pi_uni_model(variant)}/pretrained_model"


def pi_uni_train_reports(variant: str) -> ReportPaths:
    return stage_reports(f"pi_uni/train/{variant}")


def pi_uni_train_curve(variant: str) -> str:
    return f"reports/pi_uni/train/{variant}/curve.csv"


def pi_uni_privileged_model(space: str) -> str:
    """The privileged-state reference trained with the arm in action space `space`."""
    return f"{PI_UNI_PRIVILEGED_MODEL}/{space}"


# report: every result beside the paper's
SUMMARY = ReportPaths("reports/summary.json", "reports/summary.metrics.json")
SUMMARY_MD = "reports/summary.md"
SUMMARY_PLOT = "reports/summary.png"
SUMMARY_ROWS = "reports/summary_rows.csv"  # the measured rows, for `dvc plots diff`

STAGE_REPORTS = {"hand_vla_eval": HAND_VLA_EVAL, "pi_uni_eval": PI_UNI_EVAL}  # stages whose report is not reports/<stage>/


def report_of_stage(stage: str) -> ReportPaths:
    """Where stage `stage` writes its report and headline metrics."""
    return STAGE_REPORTS.get(stage, stage_reports(stage))


FOREACH_OUTPUTS = {  # a foreach stage's per-item paths
    "hand_vla": lambda v: (hand_vla_model(v), hand_vla_train_curve(v)),
    "pi_uni": lambda v: (pi_uni_model(v), pi_uni_train_curve(v)),
}
FOREACH_REPORTS = {"hand_vla": hand_vla_train_reports, "pi_uni": pi_uni_train_reports}  # a foreach stage's per-item report and headline


def all_reports(stage_names: tuple[str, ...] | list[str] = ()) -> list[ReportPaths]:
    """Every stage's ReportPaths: the constants of this module and, for each `<stage>@<item>` of a
    foreach stage in `stage_names`, that item's."""
    out = [v for v in globals().values() if isinstance(v, ReportPaths)]
    for name in stage_names:
        stage, _, item = name.partition("@")
        if item and stage in FOREACH_REPORTS:
            out.append(FOREACH_REPORTS[stage](item))
    return out


# benchmarks
BENCH_SIM = bench_reports("sim")
BENCH_TELEOP = bench_reports("teleop")
BENCH_POLICY = bench_reports("policy")
BENCH_PARALLEL = bench_reports("parallel")
BENCH_SESSION_LOGS = bench_reports("session_logs")
BENCH_DAG = bench_reports("dag")

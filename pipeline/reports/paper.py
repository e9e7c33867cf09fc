"""The paper's results (arXiv 2511.00139, ../shared/reference/paper-notes.md), one row each, and where ours come from.

Each row names the stage that produces our figure. A row whose stage is not in the DAG yet, or has
not run, has no source result and reads `missing` in the summary: never a placeholder number. A
stage that lands adds its rows' `source` here (a function of the loaded stage reports).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from pipeline.eval.stats import rate_summary

Reports = Mapping[str, Mapping[str, Any]]  # stage name -> its report.json (absent: not run / not built)


@dataclass(frozen=True)
class Ours:
    """Our figure for one row. kind `rate`: a success rate over n trials (Wilson 95% interval); `trials`
    maps a trial key to success, so two rows on the same trials can be compared pairwise (McNemar).
    kind `value`: a modelled quantity (trajectories/hour/person) over n sessions, no interval."""

    kind: Literal["rate", "value"]
    value: float
    n: int
    successes: int | None = None
    ci95: tuple[float, float] | None = None
    trials: Mapping[Hashable, bool] | None = field(default=None, repr=False)
    note: str = ""

    @classmethod
    def rate(cls, trials: Mapping[Hashable, bool], note: str = "") -> Ours:
        s = rate_summary(sum(bool(v) for v in trials.values()), len(trials))
        return cls("rate", s["rate"], s["trials"], s["success"], (s["ci95_low"], s["ci95_high"]), dict(trials), note)


@dataclass(frozen=True)
class PaperRow:
    """One result of the paper. `paper`: its figure (percent for rates, else `unit`), None where the paper
    reports it in words only (`paper_text`). `compare_to`: the key of the row of the same table this one is
    compared with (the paper's ordering of the two is the direction to reproduce)."""

    table: str
    key: str
    result: str
    paper: float | None
    unit: str
    stage: str
    source: Callable[[Reports], Ours | None] | None = None
    compare_to: str | None = None
    paper_text: str = ""


TABLES: dict[str, str] = {
    "dexgrasp_vla": "DexGrasp-VLA hand policy, cluttered tabletop, handheld",
    "occlusion": "Tactile ablation: 3 s visible grasping, then 10 s of full visual occlusion",
    "pi_uni": "End-to-end arm-hand VLA pi_uni, pick-and-place over 50 objects",
    "enhancement": "Arm-Hand Feature Enhancement ablation",
    "tactile_unified": "Tactile features inside the unified arm-hand policy",
    "corrective": "Corrective rounds k = 1..n",
    "collection_rate": "Collection rate, trajectories/hour/person",
    "appendix": "Appendix tasks",
}
SIMULATED = "simulated operator model, not people"


def _teleop_rate(variant: str) -> Callable[[Reports], Ours | None]:
    def source(reports: Reports) -> Ours | None:
        r = reports.get("teleop_demo")
        if not r or "operator_time" not in r:
            return None
        n = int(r["variants"][variant]["success"]["trials"])
        return Ours("value", round(float(r["operator_time"][variant]["trajectories_per_hour"]), 1), n,
                    note=f"{SIMULATED}: operator-time model over {n} simulated sessions")  # fmt: skip

    return source


def _hand_grasp(policy: str, split: str) -> Callable[[Reports], Ours | None]:
    def source(reports: Reports) -> Ours | None:
        r = reports.get("lstm_hand_eval")
        if not r:
            return None
        trials = {(t["split"], t["trial"]): bool(t["success"]) for t in r["trials"] if t["policy"] == policy and t["split"] == split}
        return Ours.rate(trials, f"handheld grasp, {SIMULATED}") if trials else None

    return source


def _teleop_success(variant: str) -> Callable[[Reports], Ours | None]:
    def source(reports: Reports) -> Ours | None:
        r = reports.get("teleop_demo")
        if not r:
            return None
        s = r["variants"][variant]["success"]
        return Ours("rate", s["rate"], s["trials"], s["success"], (s["ci95_low"], s["ci95_high"]), note=f"pick-and-place, {SIMULATED}")

    return source


def _hand_vla(policy: str, protocol: str, split: str | None = None) -> Callable[[Reports], Ours | None]:
    """A policy's paired trials on one protocol of hand_vla_eval (all splits, or one)."""

    def source(reports: Reports) -> Ours | None:
        r = reports.get("hand_vla_eval")
        if not r:
            return None
        trials = {(t["split"], t["trial"]): bool(t["success"]) for t in r["trials"]
                  if t["policy"] == policy and t["protocol"] == protocol and split in (None, t["split"])}  # fmt: skip
        if policy.endswith("_scratch") or r.get("init", "scratch") == "scratch":
            init = "trained from scratch"
        elif policy.endswith("_full"):
            init = "full fine-tuning from the base model"
        else:
            init = "SFT from the base model (frozen vision)"
        return Ours.rate(trials, f"handheld, {SIMULATED}; {init}") if trials else None

    return source


def _sa_rate(variant: str) -> Callable[[Reports], Ours | None]:
    """sa_demos' modelled trajectories/hour/person of one variant (shared autonomy with the DexGrasp-VLA copilot)."""

    def source(reports: Reports) -> Ours | None:
        r = reports.get("sa_demos")
        if not r or "operator_time" not in r:
            return None
        n = int(r["attempts"][variant]["attempts"])
        return Ours("value", round(float(r["operator_time"][variant]["trajectories_per_hour"]), 1), n,
                    note=f"{SIMULATED}: operator-time model over {n} simulated sessions; DexGrasp-VLA copilot")  # fmt: skip

    return source


def _pi_uni(policy: str, split: str | None = None, protocol: str = "main") -> Callable[[Reports], Ours | None]:
    """A policy's paired trials in pi_uni_eval (`main` plan or `occlusion`; all splits, or one)."""

    def source(reports: Reports) -> Ours | None:
        r = reports.get("pi_uni_eval")
        if not r:
            return None
        rows = r["trials"] if protocol == "main" else r["occlusion_trials"]
        trials = {t["index"]: bool(t["success"]) for t in rows if t["policy"] == policy and split in (None, t["split"])}
        where = "pick-and-place" + (", scene cameras occluded from the grasp's start" if protocol == "occlusion" else "")
        return Ours.rate(trials, f"{where}, arm action {r['action_space']}, learned from {SIMULATED}") if trials else None

    return source


def _grasp_check(reports: Reports) -> Ours | None:
    r = reports.get("grasp_check")
    return Ours.rate({o["name"]: bool(o["held"]) for o in r["objects"]}, "scripted lift-and-hold, one trial per object") if r else None


_P = PaperRow
PAPER_ROWS: tuple[PaperRow, ...] = (
    _P("dexgrasp_vla", "clutter", "DexGrasp-VLA, overall", 95.5, "%", "hand_vla_eval", _hand_vla("vla_force_spatial", "clutter")),
    _P("occlusion", "pi_hand_origin", "pi_hand-origin (from pi_0)", 21.0, "%", "hand_vla_eval", _hand_vla("vla_none", "occlusion")),
    _P("occlusion", "force", "force tactile f_tac-f", 70.0, "%", "hand_vla_eval", _hand_vla("vla_force", "occlusion"),
       compare_to="pi_hand_origin"),
    _P("occlusion", "force_spatial", "force + spatial tactile f_tac-f + f_tac-s", 90.0, "%", "hand_vla_eval",
       _hand_vla("vla_force_spatial", "occlusion"), compare_to="force"),
    _P("pi_uni", "overall", "pi_uni (enhance), all 50 objects", 88.7, "%", "pi_uni_eval", _pi_uni("uni_enhance")),
    _P("pi_uni", "seen", "pi_uni (enhance), seen objects", 91.7, "%", "pi_uni_eval", _pi_uni("uni_enhance", "arm_train")),
    _P("pi_uni", "unseen", "pi_uni (enhance), unseen objects", 85.6, "%", "pi_uni_eval", _pi_uni("uni_enhance", "unseen")),
    _P("enhancement", "xhand_origin", "Xhand: pi_uni-origin", 88.0, "%", "pi_uni_eval", _pi_uni("uni_origin")),
    _P("enhancement", "xhand_enhance", "Xhand: pi_uni-enhance", 95.0, "%", "pi_uni_eval", _pi_uni("uni_enhance"), compare_to="xhand_origin"),
    _P("enhancement", "ry_h2_origin", "RY-H2 (ours: coupled6): pi_uni-origin", 71.0, "%", "enhancement_eval"),
    _P("enhancement", "ry_h2_enhance", "RY-H2 (ours: coupled6): pi_uni-enhance", 81.0, "%", "enhancement_eval", compare_to="ry_h2_origin"),
    _P("enhancement", "occluded_origin", "Xhand, camera occlusion: pi_uni-origin", 19.0, "%", "pi_uni_eval", _pi_uni("uni_origin", protocol="occlusion")),
    _P("enhancement", "occluded_enhance", "Xhand, camera occlusion: pi_uni-enhance", 58.0, "%", "pi_uni_eval",
       _pi_uni("uni_enhance", protocol="occlusion"), compare_to="occluded_origin"),
    _P("tactile_unified", "without", "unified policy without tactile", 95.0, "%", "tactile_unified_eval"),
    _P("tactile_unified", "with", "unified policy with tactile (uniform fusion)", 82.0, "%", "tactile_unified_eval", compare_to="without"),
    _P("corrective", "round_1", "round 1: + 50 orientation-recovery trajectories", None, "%", "corrective_round",
       paper_text="handles orientation failures better than round 0"),
    _P("corrective", "round_2", "round 2: + 50 corner-case trajectories", None, "%", "corrective_round",
       compare_to="round_1", paper_text="improves corner placements over round 1"),
    _P("collection_rate", "main_full", "main dataset, full teleoperation", 90.0, "trajectories/hour/person", "sa_demos", _sa_rate("full")),
    _P("collection_rate", "main_shared", "main dataset, shared autonomy (DexGrasp-VLA copilot)", 110.0, "trajectories/hour/person", "sa_demos",
       _sa_rate("shared"), compare_to="main_full"),
    _P("collection_rate", "corrective_full", "corrective data, full teleoperation", 80.0, "trajectories/hour/person", "corrective_round"),
    _P("collection_rate", "corrective_shared", "corrective data, shared autonomy", 100.0, "trajectories/hour/person", "corrective_round",
       compare_to="corrective_full"),
    _P("appendix", "gripper_task_1", "long-horizon gripper task 1", 65.0, "%", "appendix_tasks"),
    _P("appendix", "gripper_task_2", "long-horizon gripper task 2", 90.0, "%", "appendix_tasks"),
    _P("appendix", "gripper_task_3", "long-horizon gripper task 3", 70.0, "%", "appendix_tasks"),
    _P("appendix", "peg_base", "peg-in-hole", 70.0, "%", "appendix_tasks"),
    _P("appendix", "peg_recovery", "peg-in-hole + 20 recovery trajectories", 90.0, "%", "appendix_tasks", compare_to="peg_base"),
)  # fmt: skip

# Results of this pipeline the paper gives no figure for: the bootstrap the paper's results build on.
PIPELINE_ROWS: tuple[PaperRow, ...] = (
    _P("pipeline", "grasp_check", "scripted grasp holds the object (all 110)", None, "%", "grasp_check", _grasp_check),
    _P("pipeline", "force_adaptive_hand_train", "force-adaptive controller, hand_train objects", None, "%", "lstm_hand_eval",
       _hand_grasp("force_adaptive", "hand_train")),
    _P("pipeline", "force_adaptive_unseen", "force-adaptive controller, unseen objects", None, "%", "lstm_hand_eval",
       _hand_grasp("force_adaptive", "unseen")),
    _P("pipeline", "lstm_hand_train", "LSTM hand policy, hand_train objects", None, "%", "lstm_hand_eval", _hand_grasp("lstm", "hand_train")),
    _P("pipeline", "lstm_unseen", "LSTM hand policy, unseen objects", None, "%", "lstm_hand_eval", _hand_grasp("lstm", "unseen")),
    _P("pipeline", "teleop_shared", "pick-and-place, shared autonomy (force-adaptive copilot)", None, "%", "teleop_demo",
       _teleop_success("shared")),
    _P("pipeline", "teleop_full", "pick-and-place, full teleoperation", None, "%", "teleop_demo", _teleop_success("full")),
    _P("pipeline", "dexgrasp_vla_hand_train", "DexGrasp-VLA (force + spatial), clutter, hand_train objects", None, "%", "hand_vla_eval",
       _hand_vla("vla_force_spatial", "clutter", "hand_train")),
    _P("pipeline", "dexgrasp_vla_unseen", "DexGrasp-VLA (force + spatial), clutter, unseen objects", None, "%", "hand_vla_eval",
       _hand_vla("vla_force_spatial", "clutter", "unseen")),
    _P("pipeline", "dexgrasp_vla_scratch", "DexGrasp-VLA (force + spatial) trained from scratch, clutter", None, "%", "hand_vla_eval",
       _hand_vla("vla_force_spatial_scratch", "clutter")),
    _P("pipeline", "dexgrasp_vla_full", "DexGrasp-VLA (force + spatial), full fine-tuning from the base, clutter", None, "%", "hand_vla_eval",
       _hand_vla("vla_force_spatial_full", "clutter")),
    _P("pipeline", "lstm_clutter", "LSTM expert in clutter (triggered at the pre-grasp)", None, "%", "hand_vla_eval",
       _hand_vla("lstm", "clutter")),
    _P("pipeline", "teleop_rate_shared", "reference: shared autonomy with the force-adaptive copilot (teleop_demo), traj/h", None,
       "trajectories/hour/person", "teleop_demo", _teleop_rate("shared")),
    _P("pipeline", "teleop_rate_full", "reference: full teleoperation (teleop_demo), traj/h", None, "trajectories/hour/person", "teleop_demo",
       _teleop_rate("full")),
    _P("pipeline", "pi_uni_privileged", "pi_uni's privileged-state reference (no camera), pick-and-place over 50 objects", None, "%",
       "pi_uni_eval", _pi_uni("privileged_state")),
    _P("pipeline", "pi_uni_scripted", "the scripted expert that collected sa_demos, pick-and-place over 50 objects", None, "%",
       "pi_uni_eval", _pi_uni("scripted_expert")),
)  # fmt: skip

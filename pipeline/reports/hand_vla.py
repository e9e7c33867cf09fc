"""The DexGrasp-VLA evaluation report: success per policy, protocol and split with Wilson 95 % intervals,
McNemar's exact test for each compared pair (Holm-corrected within a protocol), a per-object table and
one figure (docs/hand_vla_eval.md)."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

from pipeline.config import FULL_SUFFIX, SCRATCH_SUFFIX
from pipeline.eval.stats import holm, paired_comparison
from pipeline.reports.success import bar_chart, figure, fraction_table, group, save, success_rates

NOTE = ("handheld mode with the simulated handheld operator model: every figure depends on that model; "
        "triggered policies start at the simulator's pre-grasp moment, the VLAs decide themselves when to close")  # fmt: skip
ALPHA = 0.05


def comparisons(rows: Sequence[dict[str, Any]], pairs: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
    """McNemar's exact test for each (a, b) on their shared trials, Holm's correction across `pairs`."""
    by_policy = {p: {(r["split"], r["trial"]): bool(r["success"]) for r in rs} for p, rs in group(rows, lambda r: r["policy"]).items()}
    tests = [{"first": a, "second": b, **paired_comparison(by_policy[a], by_policy[b])} for a, b in pairs if a in by_policy and b in by_policy]
    for t, p in zip(tests, holm([t["p_value"] for t in tests])):
        t["p_holm"] = round(p, 6)
        t["p_value"] = round(t["p_value"], 6)
        t["verdict"] = ("first better" if t["only_first"] > t["only_second"] else "second better") if p < ALPHA else "no difference at alpha 0.05"
    return tests


def compared_pairs(policies: Sequence[str], learned: Sequence[str]) -> list[tuple[str, str]]:
    """Every pair of the paper's learned variants, each `_scratch` / `_full` comparison against the same
    input from the base on the SFT path, then each paper variant against each baseline."""
    baselines = [p for p in policies if p not in learned]
    paper = [p for p in learned if not p.endswith((SCRATCH_SUFFIX, FULL_SUFFIX))]
    suffixed = [(p.removesuffix(SCRATCH_SUFFIX).removesuffix(FULL_SUFFIX), p) for p in learned if p not in paper]
    return [*combinations(paper, 2), *((a, b) for a, b in suffixed if a in paper), *((v, b) for v in paper for b in baselines)]


def summarise(rows: Sequence[dict[str, Any]], learned: Sequence[str]) -> dict[str, Any]:
    """Trial rows (policy, triggered, protocol, split, object, trial, success, ...) -> the report."""
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    report: dict[str, Any] = {"policies": {p: {"triggered": next(r["triggered"] for r in rows if r["policy"] == p)} for p in policies}}
    for protocol, rs in group(rows, lambda r: r["protocol"]).items():
        overall = success_rates(rs, lambda r: r["policy"])
        by_split = success_rates(rs, lambda r: f"{r['policy']}/{r['split']}")
        report[protocol] = {
            "success": {p: overall[p] | {"by_split": {k.split("/", 1)[1]: v for k, v in by_split.items() if k.split("/", 1)[0] == p}} for p in policies},
            "comparisons": comparisons(rs, compared_pairs(policies, [p for p in learned if p in policies])),
            "per_object": fraction_table(rs, lambda r: f"{r['split']}/{r['object']}", lambda r: r["policy"]),
            "sim_unstable": sum(bool(r["sim_unstable"]) for r in rs),
            "trials_per_policy": len(rs) // len(policies),
        }
    report["note"] = NOTE
    return report


def headline(report: dict[str, Any]) -> tuple[str, ...]:
    """The metrics `dvc exp show` lists: each learned policy's clutter rate and the paper's variants'
    occlusion rate (the `_scratch` / `_full` comparisons' occlusion, the triggered baselines, intervals
    and n: report.json and the summary)."""
    learned = [p for p, v in report["policies"].items() if not v["triggered"]]
    keys = [f"clutter.success.{p}.rate" for p in learned]
    keys += [f"occlusion.success.{p}.rate" for p in learned if not p.endswith((SCRATCH_SUFFIX, FULL_SUFFIX))]
    return tuple(k for k in keys if k.split(".")[0] in report)


def _label(policy: str, triggered: bool) -> str:
    """A bar's label: a comparison variant's suffix on a line of its own (the long names overlap), (trigger) likewise."""
    for suffix, what in ((SCRATCH_SUFFIX, "from scratch"), (FULL_SUFFIX, "full fine-tune")):
        if policy.endswith(suffix):
            return f"{policy.removesuffix(suffix)}\n({what})"
    return policy + ("\n(trigger)" if triggered else "")


def plot(report: dict[str, Any], path: str | Path) -> Path:
    """Success with Wilson 95 % intervals, policy by policy, one panel per protocol (clutter by split too)."""
    policies = list(report["policies"])
    protocols = [p for p in ("clutter", "occlusion") if p in report]
    fig, axes = figure(len(protocols), 1.1 * len(policies) + 2.5, 3.8)
    for ax, protocol in zip(axes, protocols):
        success = report[protocol]["success"]
        bar_chart(ax, {_label(p, report["policies"][p]["triggered"]): success[p] for p in policies})
        n = report[protocol]["trials_per_policy"]
        ax.set_title(f"{protocol} ({n} paired trials per policy)", fontsize=9)
    fig.suptitle("DexGrasp-VLA, handheld, simulated operator", fontsize=10)
    return save(fig, path)

"""The cross-simulator report: success per policy in MuJoCo, in PyBullet and (vision policies) on
PyBullet's physics with MuJoCo's images, Wilson 95 % intervals, transfer ratios with their bootstrap
intervals, and one figure (docs/crosssim.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.reports.success import figure, save

NOTE = ("handheld clutter grasping with the simulated handheld operator model, the same in both simulators: every figure "
        "depends on it. For the vision-free policies (force_adaptive, lstm) only the physics differs between the runs of a "
        "trial: MuJoCo's soft elliptic-cone contacts vs Bullet's LCP contacts, and the operator's weld built to match "
        "MuJoCo's. For a VLA, 'pybullet' changes physics and renderer (Bullet's TinyRenderer), 'pybullet_mujoco_images' "
        "the physics only (MuJoCo draws Bullet's state).")  # fmt: skip
LABELS = {"mujoco": "MuJoCo", "pybullet": "PyBullet", "pybullet_mujoco_images": "PyBullet physics,\nMuJoCo images"}
COLOURS = {"mujoco": "#4c72b0", "pybullet": "#dd8452", "pybullet_mujoco_images": "#55a868"}


PHYSICS_ONLY = ("pybullet_mujoco_images", "pybullet")  # the run that changes the physics alone: a VLA's, then the others'


def physics_only(transfer: Mapping[str, Any]) -> str:
    """The simulator whose ratio measures the contact model alone for this policy."""
    return next(s for s in PHYSICS_ONLY if s in transfer)


def headline(summary: Mapping[str, Any]) -> list[str]:
    """Metric keys: each policy's transfer ratio with only the physics changed (a VLA's on MuJoCo's images;
    its ratio with Bullet's renderer too is in the report)."""
    return [f"summary.{p}.transfer.{physics_only(v['transfer'])}.ratio" for p, v in summary.items()]


def table(summary: Mapping[str, Any]) -> str:
    """A Markdown table: one row per policy and simulator."""
    lines = ["| policy | simulator | success (95 % CI), n | transfer ratio (95 % bootstrap CI) | McNemar p |", "|---|---|---|---|---|"]
    for policy, v in summary.items():
        for sim, s in v["success"].items():
            cell = f"{100 * s['rate']:.1f} % ({100 * s['ci95_low']:.1f}-{100 * s['ci95_high']:.1f}), n = {s['trials']}"
            t = v["transfer"].get(sim)
            ratio = "reference" if t is None else ("undefined" if t["ratio"] is None else f"{t['ratio']:.2f} ({t['ci_low']:.2f}-{t['ci_high']:.2f})")
            p = "" if t is None else (f"{t['mcnemar']['p_value']:.3g}" if t["mcnemar"]["p_value"] > 0 else "< 1e-6")
            lines.append(f"| {policy} | {sim} | {cell} | {ratio} | {p} |")
    return "\n".join(lines)


def difference_table(differences: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of transfer-ratio differences between policies (second minus first)."""
    lines = ["| second - first | simulator | ratio difference (95 % paired bootstrap CI) |", "|---|---|---|"]
    for d in differences:
        cell = "undefined" if d["difference"] is None else f"{d['difference']:+.2f} ({d['ci_low']:+.2f} to {d['ci_high']:+.2f})"
        lines.append(f"| {d['second']} - {d['first']} | {d['simulator']} | {cell} |")
    return "\n".join(lines)


def plot(summary: Mapping[str, Any], path: str | Path, sims: Sequence[str] = tuple(LABELS)) -> Path:
    """Grouped bars: per policy, success in each simulator with Wilson 95 % error bars; ratios above."""
    policies = list(summary)
    fig, (ax,) = figure(1, 1.5 * len(policies) + 3.0, 4.2)
    width = 0.8 / len(sims)
    for k, sim in enumerate(sims):
        xs, rates, lo, hi = [], [], [], []
        for i, p in enumerate(policies):
            s = summary[p]["success"].get(sim)
            if s is None:
                continue
            xs.append(i + (k - (len(sims) - 1) / 2) * width)
            rates.append(s["rate"])
            lo.append(s["rate"] - s["ci95_low"])
            hi.append(s["ci95_high"] - s["rate"])
        ax.bar(xs, rates, width, yerr=[lo, hi], capsize=3, color=COLOURS.get(sim), label=LABELS.get(sim, sim))
    for i, p in enumerate(policies):
        ratios = [f"{summary[p]['transfer'][s]['ratio']:.2f}" if summary[p]["transfer"][s]["ratio"] is not None else "-"
                  for s in sims if s in summary[p]["transfer"]]  # fmt: skip
        ax.text(i, 1.08, "ratio " + " / ".join(ratios), ha="center", fontsize=7)
    ax.set_xticks(np.arange(len(policies)), policies, fontsize=8)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("success rate (95% CI)")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Cross-simulator transfer, handheld clutter grasping (simulated operator)", fontsize=9)
    return save(fig, path)

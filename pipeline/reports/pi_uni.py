"""The pi_uni report's figure: success of every policy on the main plan (overall, seen, unseen) and of the
pi_uni variants under camera occlusion, with Wilson 95 % intervals, beside the paper's numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.reports.success import figure, save

PAPER = {"uni_origin": 0.88, "uni_enhance": 0.95}  # Xhand, the paper's enhancement table
PAPER_OCCLUDED = {"uni_origin": 0.19, "uni_enhance": 0.58}


def plot(report: dict[str, Any], path: str | Path) -> Path:
    main, occluded = report["main"]["policies"], report.get("occlusion", {}).get("policies", {})
    fig, axes = figure(2, 5.0, 3.4)
    groups = ("overall", "arm_train", "unseen")
    for i, (name, s) in enumerate(main.items()):
        rates = [s["success"] if g == "overall" else s["splits"].get(g) for g in groups]
        xs = [j + i * 0.8 / len(main) for j in range(len(groups))]
        ys = [r["rate"] if r else 0.0 for r in rates]
        err = [[r["rate"] - r["ci95_low"] if r else 0 for r in rates], [r["ci95_high"] - r["rate"] if r else 0 for r in rates]]
        axes[0].bar(xs, ys, width=0.8 / len(main), yerr=err, capsize=3, label=name)
    axes[0].set_xticks([j + 0.4 - 0.4 / len(main) for j in range(len(groups))], ["overall", "seen", "unseen"], fontsize=8)
    axes[0].set_ylim(0, 1.05)
    axes[0].set_ylabel("placed (95% CI)")
    axes[0].set_title("pick-and-place, 50 objects", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    names = [n for n in PAPER if n in main]
    for j, n in enumerate(names):
        ours = [main[n]["success"], occluded.get(n, {}).get("success")]
        for k, (r, paper) in enumerate(zip(ours, (PAPER[n], PAPER_OCCLUDED[n]))):
            if r is None:
                continue
            x = k + j * 0.4
            axes[1].bar(x, r["rate"], width=0.4, yerr=[[r["rate"] - r["ci95_low"]], [r["ci95_high"] - r["rate"]]], capsize=3,
                        color="tab:blue" if j == 0 else "tab:orange", label=n if k == 0 else None)  # fmt: skip
            axes[1].plot([x - 0.2, x + 0.2], [paper, paper], color="black", lw=1.5, ls="--", label="paper" if (j, k) == (0, 0) else None)
    axes[1].set_xticks([0.2, 1.2], ["cameras on", "scene cameras occluded"], fontsize=8)
    axes[1].set_ylim(0, 1.05)
    axes[1].set_title("Arm-Hand Feature Enhancement (dashes: the paper)", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper right")
    return save(fig, path, dpi=110)

"""The results summary: every result of the paper beside ours, with n, a Wilson 95% interval and whether
the paper's direction is reproduced (the `report` stage; the rows are in pipeline/reports/paper.py).

Direction, for a row compared with another of its table (an ablation): the same ordering as the paper's,
by McNemar's exact test on the paired trials at alpha = 0.05, Holm-corrected across the comparisons of
that table. A modelled value (trajectories/hour) has no trials: its direction is the sign alone, marked
untested. A row without a compared row has no direction; it says whether the paper's figure lies in
our interval.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pipeline.eval.stats import holm, paired_comparison
from pipeline.reports.paper import PAPER_ROWS, PIPELINE_ROWS, SIMULATED, TABLES, Ours, PaperRow, Reports
from pipeline.reports.success import PALETTE, save

ALPHA = 0.05
BUDGET_S = 7200.0  # the default `dvc repro` on a fresh clone, 2 cores (issue 12)
README_START = "<!-- results:start (generated from reports/summary.json by `python -m pipeline.reports.summary`) -->"
README_END = "<!-- results:end -->"


def _ours(row: PaperRow, reports: Reports) -> Ours | None:
    return row.source(reports) if row.source is not None else None


def _ours_json(o: Ours | None) -> dict[str, Any] | None:
    if o is None:
        return None
    out: dict[str, Any] = {"kind": o.kind, "value": o.value, "n": o.n}
    if o.kind == "rate":
        out |= {"successes": o.successes, "ci95": list(o.ci95 or ())}
    return out | ({"note": o.note} if o.note else {})


def _in_interval(row: PaperRow, o: Ours) -> bool | None:
    if row.paper is None or o.kind != "rate" or o.ci95 is None:
        return None
    return o.ci95[0] <= row.paper / 100 <= o.ci95[1]


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def _directions(rows: Sequence[PaperRow], ours: Mapping[str, Ours | None]) -> dict[str, dict[str, Any]]:
    """Per compared row of one table: the test, Holm-adjusted across that table's tested comparisons."""
    by_key = {r.key: r for r in rows}
    out: dict[str, dict[str, Any]] = {}
    tested: list[str] = []
    for r in rows:
        if r.compare_to is None:
            continue
        a, b = ours.get(r.compare_to), ours.get(r.key)
        base = by_key[r.compare_to]
        want = _sign(r.paper - base.paper) if r.paper is not None and base.paper is not None else 1  # words only: "improves"
        d: dict[str, Any] = {"compared_with": r.compare_to, "paper_sign": want}
        if a is None or b is None:
            out[r.key] = d | {"verdict": "missing"}
            continue
        d["ours_sign"] = _sign(b.value - a.value)
        if a.trials is not None and b.trials is not None:
            d |= {"test": "McNemar exact, Holm across the table", **paired_comparison(a.trials, b.trials)}
            tested.append(r.key)
        else:
            same = d["ours_sign"] == want
            d |= {"test": "none (modelled values, no paired trials)", "verdict": "same direction, untested" if same else "opposite, untested"}
        out[r.key] = d
    for key, p_adj in zip(tested, holm([out[k]["p_value"] for k in tested])):
        d = out[key]
        d["p_holm"] = round(p_adj, 6)
        d["p_value"] = round(d["p_value"], 6)
        significant = p_adj < ALPHA
        d["verdict"] = "reproduced" if significant and d["ours_sign"] == d["paper_sign"] else "reversed" if significant else "not significant"
    return out


def _row_json(row: PaperRow, o: Ours | None, direction: dict[str, Any] | None) -> dict[str, Any]:
    out: dict[str, Any] = {"key": f"{row.table}.{row.key}", "result": row.result, "paper": row.paper, "unit": row.unit, "stage": row.stage}
    if row.paper_text:
        out["paper_text"] = row.paper_text
    out["ours"] = _ours_json(o)
    out["status"] = "missing" if o is None else "measured"
    if direction is not None:
        out["direction"] = direction
    elif o is not None and (inside := _in_interval(row, o)) is not None:
        out["paper_in_ci95"] = inside
    return out


def build(reports: Reports, dag: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The summary (reports/summary.json) from the loaded stage reports and, if given, reports/bench/dag.json."""
    tables = []
    for table, title in TABLES.items():
        rows = [r for r in PAPER_ROWS if r.table == table]
        ours = {r.key: _ours(r, reports) for r in rows}
        directions = _directions(rows, ours)
        tables.append({"table": table, "title": title, "rows": [_row_json(r, ours[r.key], directions.get(r.key)) for r in rows]})
    pipeline = [_row_json(r, _ours(r, reports), None) for r in PIPELINE_ROWS]
    paper_rows = [r for t in tables for r in t["rows"]]
    verdicts = [r["direction"]["verdict"] for r in paper_rows if "direction" in r and r["direction"]["verdict"] != "missing"]
    out: dict[str, Any] = {
        "tables": tables,
        "pipeline": pipeline,
        "counts": {
            "paper_rows": len(paper_rows), "measured": sum(r["status"] == "measured" for r in paper_rows),
            "missing": sum(r["status"] == "missing" for r in paper_rows),
            "comparisons_measured": len(verdicts), "reproduced": verdicts.count("reproduced"),
        },  # fmt: skip
        "stages_read": sorted(reports),
        "note": f"Every figure here comes from MuJoCo simulation; every operator is a {SIMULATED}. "
        "Direction: McNemar's exact test on paired trials, alpha 0.05, Holm across the comparisons of one table.",
    }
    if dag is not None:
        out["dag"] = {"total_wall_time_s": dag["total_wall_time_s"], "budget_s": BUDGET_S, "within_budget": dag["total_wall_time_s"] <= BUDGET_S,
                      "stages": len(dag["stages"])}  # fmt: skip
    return out


OWN_HEADLINE = ("hand_vla_eval",)  # stages whose headline metrics already hold their paper rows' rates


def metrics(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The headline figures `dvc exp show` / `dvc metrics diff` list: the counts and each measured paper row
    that its stage's own metrics do not already list (the pipeline rows and hand_vla_eval's rates are
    those stages' metrics; the DAG time is bench_dag's)."""
    ours: dict[str, dict[str, float]] = {}
    for row in (r for t in summary["tables"] for r in t["rows"]):
        if row["ours"] is not None and row.get("stage") not in OWN_HEADLINE:
            table, key = row["key"].split(".", 1)
            ours.setdefault(table, {})[key] = row["ours"]["value"]
    c = summary["counts"]
    return {"counts": {k: c[k] for k in ("measured", "reproduced")}, "ours": ours}  # missing = paper rows - measured (report.json)


# ---------------------------------------------------------------- text


def _fmt_paper(row: Mapping[str, Any]) -> str:
    if row["paper"] is None:
        return row.get("paper_text", "—")
    return f"{row['paper']:g} %" if row["unit"] == "%" else f"{row['paper']:g} traj/h"


def _fmt_ours(row: Mapping[str, Any]) -> str:
    o = row["ours"]
    if o is None:
        return "missing"
    if o["kind"] == "rate":
        lo, hi = o["ci95"]
        return f"{100 * o['value']:.1f} % ({o['successes']}/{o['n']}; {100 * lo:.1f}–{100 * hi:.1f})"
    return f"{o['value']:g} traj/h (n = {o['n']} sessions, modelled)"


def _fmt_direction(row: Mapping[str, Any]) -> str:
    if "direction" in row:
        d = row["direction"]
        extra = f", p_Holm = {d['p_holm']:.3g}" if "p_holm" in d else ""
        return f"{d['verdict']} (vs {d['compared_with']}{extra})"
    if "paper_in_ci95" in row:
        return "paper's figure inside our 95 % CI" if row["paper_in_ci95"] else "paper's figure outside our 95 % CI"
    return "—"


def _table_md(rows: Sequence[Mapping[str, Any]], with_stage: bool = True) -> list[str]:
    head = "| result | paper | ours (n; Wilson 95 % CI) | direction |" + (" stage |" if with_stage else "")
    lines = [head, "|" + "---|" * head.count(" |")]
    for r in rows:
        cells = [r["result"], _fmt_paper(r), _fmt_ours(r), _fmt_direction(r)] + ([f"`{r['stage']}`"] if with_stage else [])
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def markdown(summary: Mapping[str, Any]) -> str:
    """reports/summary.md: one table per result table of the paper, then the pipeline's own results."""
    c = summary["counts"]
    lines = ["# Results beside the paper", "",
             f"{c['measured']} of {c['paper_rows']} paper results measured, {c['missing']} missing; "
             f"{c['reproduced']} of {c['comparisons_measured']} measured comparisons reproduced.", "", summary["note"], ""]  # fmt: skip
    if "dag" in summary:
        d = summary["dag"]
        lines += [f"Whole DAG: {d['total_wall_time_s'] / 60:.1f} min of stage wall time over {d['stages']} stages "
                  f"(budget {d['budget_s'] / 3600:g} h; reports/bench/dag.json).", ""]  # fmt: skip
    for t in summary["tables"]:
        lines += [f"## {t['title']}", "", *_table_md(t["rows"]), ""]
    lines += ["## Pipeline results without a paper figure", "", *_table_md(summary["pipeline"]), ""]
    lines += ["`missing`: the stage that produces the row has not been built or run yet. Figure: reports/summary.png.", ""]
    return "\n".join(lines)


def _short(row: Mapping[str, Any]) -> str:
    o = row["ours"]
    if o is None:
        return "missing"
    return f"{100 * o['value']:.1f}" if o["kind"] == "rate" else f"{o['value']:g}"


def readme_section(summary: Mapping[str, Any]) -> str:
    """The README's Results section: one line per result table of the paper, and the figure."""
    c = summary["counts"]
    lines = ["| result (rows) | paper | ours | direction |", "|---|---|---|---|"]
    for t in summary["tables"]:
        rows = t["rows"]
        unit = " %" if rows[0]["unit"] == "%" else " traj/h"
        if all(r["paper"] is None for r in rows):
            paper = "; ".join(r["paper_text"] for r in rows)
        else:
            paper = " / ".join(f"{r['paper']:g}" for r in rows) + unit
        ours = " / ".join(_short(r) for r in rows)
        measured = [r for r in rows if r["ours"] is not None]
        if measured:
            ours += unit + f" (n = {'/'.join(str(r['ours']['n']) for r in measured)}" + (", modelled)" if any(r["ours"]["kind"] == "value" for r in measured) else ")")
        verdicts = [r["direction"]["verdict"] for r in rows if "direction" in r and r["direction"]["verdict"] != "missing"]
        keys = " / ".join(r["key"].split(".", 1)[1] for r in rows)
        lines.append(f"| {t['title'].split(',')[0].split(':')[0]} ({keys}) | {paper} | {ours} | {'; '.join(verdicts) or '—'} |")
    return "\n".join([
        README_START, "",
        f"{c['measured']} of {c['paper_rows']} results of the paper measured so far, the rest `missing` (no stage has produced them "
        "yet); every row with n, Wilson 95 % interval, test and producing stage is in `reports/summary.md`. "
        "Simulation and simulated operators throughout.", "",
        *lines, "",
        "![ours beside the paper](reports/summary.png)", "", README_END,
    ])  # fmt: skip


def update_readme(readme: str | Path, summary: Mapping[str, Any]) -> bool:
    """Replace the README's generated Results section; True if it changed. The markers must be there."""
    path = Path(readme)
    text = path.read_text()
    if README_START not in text or README_END not in text:
        raise ValueError(f"{path}: no generated Results section (the lines {README_START!r} ... {README_END!r})")
    head, rest = text.split(README_START, 1)
    tail = rest.split(README_END, 1)[1]
    new = head + readme_section(summary) + tail
    path.write_text(new)
    return new != text


def write_rows_csv(summary: Mapping[str, Any], path: str | Path) -> Path:
    """The measured rows as a CSV for `dvc plots diff` (one bar per row and revision)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    rows = [r for t in summary["tables"] for r in t["rows"]] + list(summary["pipeline"])
    with p.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["row", "ours", "paper"])
        for r in rows:
            if r["ours"] is not None:
                scale = 100 if r["ours"]["kind"] == "rate" else 1
                w.writerow([r["key"], round(scale * r["ours"]["value"], 2), "" if r["paper"] is None else r["paper"]])
    return p


# ---------------------------------------------------------------- figure

_PANELS = {  # table(s) -> panel title, in the paper's layout
    ("dexgrasp_vla", "pi_uni"): "DexGrasp-VLA (handheld) and pi_uni",
    ("occlusion",): "Tactile ablation, 10 s occluded",
    ("enhancement",): "Arm-Hand Feature Enhancement",
    ("tactile_unified",): "Tactile in the unified policy",
    ("collection_rate",): "Collection rate (ours: modelled)",
}


def _panel(ax: Any, rows: Sequence[Mapping[str, Any]], title: str) -> None:
    percent = rows[0]["unit"] == "%"
    x = range(len(rows))
    paper = [r["paper"] if r["paper"] is not None else 0 for r in rows]
    ax.bar([i - 0.2 for i in x], paper, 0.4, color="lightgrey", edgecolor="grey", hatch="//", label="paper")
    top = 105 if percent else 1.15 * max([*paper, *(r["ours"]["value"] for r in rows if r["ours"] is not None)])
    for i, r in zip(x, rows):
        o = r["ours"]
        if o is None:
            ax.text(i + 0.2, 0.02 * top, "missing", rotation=90, ha="center", va="bottom", fontsize=7, color="firebrick")
            continue
        scale = 100 if o["kind"] == "rate" else 1
        v = scale * o["value"]
        err = [[v - scale * o["ci95"][0]], [scale * o["ci95"][1] - v]] if o["kind"] == "rate" else None
        ax.bar(i + 0.2, v, 0.4, yerr=err, capsize=4, color=PALETTE[0], label="ours" if "ours" not in ax.get_legend_handles_labels()[1] else None)
    ax.set_xticks(list(x), [r["key"].split(".", 1)[1].replace("_", "\n") for r in rows], fontsize=7)
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.set_ylim(0, top)
    ax.set_ylabel("success, % (ours: Wilson 95 % CI)" if percent else rows[0]["unit"], fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)


def _corrective_panel(ax: Any, summary: Mapping[str, Any]) -> None:
    """Success across corrective rounds k (k = 0: pi_uni before any round)."""
    by_key = {r["key"]: r for t in summary["tables"] for r in t["rows"]}
    points = [(0, by_key["pi_uni.overall"])] + [(k, by_key[f"corrective.round_{k}"]) for k in (1, 2)]
    measured = [(k, r["ours"]) for k, r in points if r["ours"] is not None]
    if measured:
        ks = [k for k, _ in measured]
        v = [100 * o["value"] for _, o in measured]
        lo = [100 * (o["value"] - o["ci95"][0]) for _, o in measured]
        hi = [100 * (o["ci95"][1] - o["value"]) for _, o in measured]
        ax.errorbar(ks, v, yerr=[lo, hi], marker="o", capsize=4, color=PALETTE[0], label="ours")
    missing = [k for k, r in points if r["ours"] is None]
    for k in missing:
        ax.text(k, 50, "missing", rotation=90, ha="center", va="center", fontsize=7, color="firebrick")
    ax.set_xticks([0, 1, 2], ["k = 0\n(pi_uni)", "k = 1\norientation", "k = 2\ncorner"], fontsize=7)
    ax.set_xlim(-0.5, 2.5)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success, %", fontsize=8)
    ax.set_title("Corrective rounds (paper: no figure; improves\nthe targeted failures)", fontsize=9)
    if measured:
        ax.legend(fontsize=7)


def plot(summary: Mapping[str, Any], path: str | Path) -> Path:
    """reports/summary.png: each ablation in the paper's layout, ours beside the paper's, and the corrective rounds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tables = {t["table"]: t for t in summary["tables"]}
    fig, grid = plt.subplots(2, 3, figsize=(13, 7))
    axes = list(grid.flat)
    for ax, (names, title) in zip(axes, _PANELS.items()):
        _panel(ax, [r for n in names for r in tables[n]["rows"]], title)
    _corrective_panel(axes[len(_PANELS)], summary)
    fig.suptitle("Ours (simulation, simulated operators) beside the paper", fontsize=10)
    return save(fig, path, dpi=90)


def main(argv: Sequence[str] | None = None) -> None:
    """`python -m pipeline.reports.summary`: regenerate the README's Results section from reports/summary.json."""
    import argparse
    import json

    from pipeline.paths import SUMMARY

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--readme", default="README.md", help="the README to update (default: README.md)")
    parser.add_argument("--summary", default=SUMMARY.report, help=f"the summary to read (default: {SUMMARY.report})")
    args = parser.parse_args(argv)
    changed = update_readme(args.readme, json.loads(Path(args.summary).read_text()))
    print(f"{args.readme}: Results section {'updated' if changed else 'already current'}")


if __name__ == "__main__":
    main()

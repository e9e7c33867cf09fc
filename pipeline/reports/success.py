"""Success tables and bar charts with Wilson 95% intervals, shared by every report.

A trial row is any mapping with a boolean `success`; tables group rows by a key function.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

from pipeline.eval.stats import rate_summary

Row = Mapping[str, Any]
PALETTE = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")


def group(rows: Sequence[Row], key: Callable[[Row], Hashable]) -> dict[Hashable, list[Row]]:
    """Rows by `key(row)`, in order of first appearance."""
    out: dict[Hashable, list[Row]] = {}
    for r in rows:
        out.setdefault(key(r), []).append(r)
    return out


def success_rates(rows: Sequence[Row], key: Callable[[Row], Hashable]) -> dict[Hashable, dict[str, float | int]]:
    """`rate_summary` (successes, trials, rate, Wilson 95% interval) per group, groups sorted."""
    groups = group(rows, key)
    return {k: rate_summary(sum(bool(r["success"]) for r in groups[k]), len(groups[k])) for k in sorted(groups)}  # type: ignore[type-var]


def fraction_table(rows: Sequence[Row], row_key: Callable[[Row], str], col_key: Callable[[Row], str] | None = None) -> dict:
    """"successes/trials" per row key (and per column key within it), keys sorted: the per-object tables."""
    def cell(rs: list[Row]) -> str:
        return f"{sum(bool(r['success']) for r in rs)}/{len(rs)}"

    table = {}
    for k, rs in sorted(group(rows, row_key).items()):
        table[k] = cell(rs) if col_key is None else {c: cell(cs) for c, cs in sorted(group(rs, col_key).items())}
    return table


def bar_chart(ax: Any, bars: Mapping[str, Mapping[str, float]], colours: Sequence[str] = PALETTE, ylabel: str = "success rate (95% CI)") -> None:
    """Bars of `rate` with asymmetric Wilson error bars (`ci95_low`, `ci95_high`) on a matplotlib axis."""
    labels = list(bars)
    rates = [bars[k]["rate"] for k in labels]
    err = [[r - bars[k]["ci95_low"] for r, k in zip(rates, labels)], [bars[k]["ci95_high"] - r for r, k in zip(rates, labels)]]
    ax.bar(range(len(labels)), rates, yerr=err, capsize=5, color=[colours[i % len(colours)] for i in range(len(labels))])
    ax.set_xticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(ylabel)


def figure(n_panels: int, width_per_panel: float, height: float = 3.5) -> tuple[Any, list[Any]]:
    """A headless matplotlib figure with `n_panels` axes side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n_panels, figsize=(width_per_panel * n_panels, height), squeeze=False)
    return fig, list(axes[0])


def save(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    import matplotlib.pyplot as plt

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p

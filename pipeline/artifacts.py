"""Writing the small artifacts every stage emits: JSON reports (numpy-safe) and CSV training curves for `dvc plots`."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def json_default(value: Any) -> Any:
    """`json.dumps(default=...)`: numpy scalars/arrays and paths -> plain JSON values (tuples become
    lists, as JSON has no tuples); anything else is a TypeError naming it."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"value {value!r} of type {type(value).__name__} is not JSON serialisable")


def write_json(path: str | Path, value: Any) -> Path:
    """`value` as indented JSON with a trailing newline at `path` (parent folders made); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(value, indent=2, default=json_default) + "\n")
    return p


def write_curve(path: str | Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> Path:
    """A training curve as CSV (columns: `columns`, else the first row's keys) for `dvc plots`."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    keys = list(columns) if columns is not None else (list(rows[0]) if rows else ["step"])
    with p.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return p


def read_curve(path: str | Path, up_to_step: int) -> list[dict[str, float | int | None]]:
    """The rows of a curve written by `write_curve` with step <= `up_to_step` (numbers parsed; '' -> None)."""
    p = Path(path)
    if not p.is_file():
        return []
    with p.open() as f:
        rows = list(csv.DictReader(f))

    def num(v: str | None) -> float | None:
        return None if v in ("", None) else float(v)

    out: list[dict[str, float | int | None]] = []
    for r in rows:
        if int(r["step"]) <= up_to_step:
            out.append({k: (int(v) if k in ("step", "epoch") else num(v)) for k, v in r.items()})
    return out


def headline(report: Mapping[str, Any], keys: Sequence[str]) -> dict[str, Any]:
    """The figures at dotted `keys` of `report`, nested as there ("a.b.c"): the few a stage declares as
    DVC metrics, so `dvc exp show` and `dvc metrics diff` stay readable. A missing key is an error."""
    out: dict[str, Any] = {}
    for key in keys:
        value: Any = report
        for part in key.split("."):
            if not isinstance(value, Mapping) or part not in value:
                raise KeyError(f"headline metric {key!r} is not in the report (no {part!r})")
            value = value[part]
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def write_report(report: Mapping[str, Any], report_path: str | Path, metrics_path: str | Path, keys: Sequence[str]) -> dict[str, Any]:
    """The full report (tables, trials, notes) at `report_path` and its headline `keys` at `metrics_path`."""
    write_json(report_path, report)
    metrics = headline(report, keys)
    write_json(metrics_path, metrics)
    return metrics


def wall_time_s() -> float:
    """Seconds since this process started (imports included): what a stage or benchmark costs in a `dvc repro`
    (every report carries it; benchmarks/dag.py adds them up). Linux: read from /proc."""
    ticks = os.sysconf("SC_CLK_TCK")
    started = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19]) / ticks
    uptime = float(Path("/proc/uptime").read_text().split()[0])
    return round(uptime - started, 1)

"""Opening a LeRobot dataset's metadata, with `datasets`' own `Features` and with the linear one -> reports/bench/dataset_open.json.

Every training run, writer check and `open_dataset` loads `meta/episodes/*.parquet` through Hugging
Face `datasets`, whose `Features` constructor is quadratic in the columns (the ~150-200 per-episode
statistics columns of a project dataset; pipeline/data/hf_features.py). This opens the metadata of
the datasets given (default: every project dataset under data/ that exists) `--repeats` times each
way, alternating so a load spike hits both alike, and reports medians and their ratio, the columns,
and whether both ways read equal episode tables.

    python -m benchmarks.dataset_open                      # the datasets of the last dvc repro
    python -m benchmarks.dataset_open --root data/base_data/handheld_xhand --repeats 7
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")

from benchmarks.probe import machine_probe_us  # noqa: E402
from pipeline.artifacts import json_default  # noqa: E402
from pipeline.data.hf_features import linear_features  # noqa: E402
from pipeline.errors import DatasetError, exit_on_error  # noqa: E402

OUT = Path("reports/bench/dataset_open.json")


def _project_datasets() -> list[Path]:
    return sorted(p.parent.parent for p in Path("data").rglob("meta/info.json") if "cache" not in p.parts)


def _open(root: Path) -> tuple[float, Any]:
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    t0 = time.perf_counter()
    meta = LeRobotDatasetMetadata(f"local/{root.name}", root=root)
    return time.perf_counter() - t0, meta


def _file_columns(root: Path) -> int:
    """Columns of the episodes parquet file(s): `datasets` builds Features over all of them before LeRobot selects a few."""
    import pyarrow.parquet as pq

    return max(len(pq.read_schema(f).names) for f in (root / "meta" / "episodes").rglob("*.parquet"))


def bench(root: Path, repeats: int) -> dict[str, Any]:
    if not (root / "meta" / "info.json").is_file():
        raise DatasetError(f"{root}: no LeRobot dataset here (no meta/info.json); run `dvc repro` first or pass --root")
    times: dict[str, list[float]] = {"upstream": [], "linear": []}
    tables = {}
    _open(root)  # first open warms the file cache and imports
    for _ in range(repeats):
        for way in times:
            if way == "linear":
                with linear_features():
                    s, meta = _open(root)
            else:
                s, meta = _open(root)
            times[way].append(s)
            tables[way] = meta.episodes
    up, lin = (statistics.median(times[w]) for w in ("upstream", "linear"))
    return {
        "dataset": str(root), "episodes": tables["linear"].num_rows, "file_columns": _file_columns(root),
        "loaded_columns": len(tables["linear"].column_names),
        "median_s": {"upstream": round(up, 4), "linear": round(lin, 4)}, "speedup": round(up / lin, 2),
        "same_table": tables["upstream"].to_pandas().equals(tables["linear"].to_pandas())
        and tables["upstream"].features == tables["linear"].features,
        "repeats": repeats,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", action="append", type=Path, help="a LeRobot dataset folder (repeatable; default: every one under data/)")
    parser.add_argument("--repeats", type=int, default=5, help="opens per way and dataset (default 5)")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    roots = args.root or _project_datasets()
    if not roots:
        raise DatasetError("no LeRobot dataset under data/: run `dvc repro` first or pass --root")
    probe = machine_probe_us()
    rows = [bench(r, args.repeats) for r in roots]
    report = {
        "what": "LeRobotDatasetMetadata(...) open, datasets' Features against pipeline.data.hf_features.linear_features(); medians, alternating",
        "datasets": rows, "machine": {"probe_us": probe, "probe_us_after": machine_probe_us(), "cpus": os.cpu_count()},
    }  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2, default=json_default) + "\n")
    for r in rows:
        print(f"{r['dataset']}: {r['file_columns']} columns, {r['median_s']['upstream']:.3f} s -> {r['median_s']['linear']:.3f} s ({r['speedup']}x), same table: {r['same_table']}")
    return report


if __name__ == "__main__":
    exit_on_error(main)

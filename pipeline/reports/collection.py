"""The report of a collection stage: episodes, frames, success per episode source, objects covered,
and the episodes left out of the dataset (unstable physics, invalid frames), which count as failures."""

from __future__ import annotations

from collections import Counter
from typing import Any

from pipeline.data.episodes import EpisodeMeta
from pipeline.reports.success import success_rates


def rejected_summary(rejected: list[dict[str, Any]]) -> dict[str, Any]:
    """How many episodes stayed out of the dataset, by kind and by object."""
    return {
        "episodes": len(rejected),
        "by_kind": dict(sorted(Counter(r["kind"] for r in rejected).items())),
        "by_object": dict(sorted(Counter(r["object_name"] for r in rejected).items())),
    }


def collection_report(metas: list[EpisodeMeta], rejected: list[dict[str, Any]], dataset: dict[str, Any], collection: dict[str, int], note: str) -> dict[str, Any]:
    rows = [{"success": m.success, "source": m.source} for m in metas] + [{"success": False, "source": r["source"]} for r in rejected]
    return {
        "episodes": len(metas),
        "frames": dataset.get("frames"),
        "success_by_source": success_rates(rows, lambda r: r["source"]),
        "objects": len({m.object_name for m in metas}),
        "rejected": rejected_summary(rejected),
        "collection": collection,
        "note": note,
    }

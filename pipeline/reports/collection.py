"""The report of a collection stage: episodes, frames, success per episode source, objects covered."""

from __future__ import annotations

from typing import Any

from pipeline.data.episodes import EpisodeMeta
from pipeline.reports.success import success_rates


def collection_report(metas: list[EpisodeMeta], dataset: dict[str, Any], collection: dict[str, int], note: str) -> dict[str, Any]:
    rows = [{"success": m.success, "source": m.source} for m in metas]
    return {
        "episodes": len(metas),
        "frames": dataset.get("frames"),
        "success_by_source": success_rates(rows, lambda r: r["source"]),
        "objects": len({m.object_name for m in metas}),
        "collection": collection,
        "note": note,
    }

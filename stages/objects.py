"""Stage `objects`: write the procedural object catalog (data/objects/catalog.parquet) and its summary."""

from __future__ import annotations

import json

from pipeline.artifacts import wall_time_s, write_report
from pipeline.errors import exit_on_error
from pipeline.paths import CATALOG, OBJECTS
from pipeline.sim.objects import catalog_summary, load_catalog, make_catalog, save_catalog
from stages._common import parse

HEADLINE = ("objects",)


def main() -> None:
    _, params = parse(__doc__)
    save_catalog(make_catalog(params.objects, params.seed), CATALOG)
    summary = catalog_summary(load_catalog(CATALOG, params.objects))  # validates what was written
    summary["wall_time_s"] = wall_time_s()
    write_report(summary, OBJECTS.report, OBJECTS.metrics, HEADLINE)
    print(json.dumps(summary))


if __name__ == "__main__":
    exit_on_error(main)

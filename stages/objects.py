"""Stage `objects`: write the procedural object catalog (data/objects/catalog.parquet)."""

from __future__ import annotations

import json

from pipeline.artifacts import write_json
from pipeline.errors import exit_on_error
from pipeline.paths import CATALOG, OBJECTS_SUMMARY
from pipeline.sim.objects import catalog_summary, load_catalog, make_catalog, save_catalog
from stages._common import parse


def main() -> None:
    _, params = parse(__doc__)
    df = make_catalog(params.objects, params.seed)
    save_catalog(df, CATALOG)
    summary = catalog_summary(load_catalog(CATALOG, params.objects))  # validates what was written
    write_json(OBJECTS_SUMMARY, summary)
    print(json.dumps(summary))


if __name__ == "__main__":
    exit_on_error(main)

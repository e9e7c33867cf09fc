"""Stage `objects`: write the procedural object catalog (data/objects/catalog.parquet)."""

from __future__ import annotations

import json

from pipeline.sim.objects import load_catalog, make_catalog, save_catalog
from stages._common import out, parse

CATALOG = "data/objects/catalog.parquet"
SUMMARY = "reports/objects/summary.json"


def main() -> None:
    _, params = parse(__doc__)
    df = make_catalog(params.objects, params.seed)
    save_catalog(df, out(CATALOG))
    catalog = load_catalog(CATALOG, params.objects)  # validates what was written
    summary = {
        "objects": len(catalog),
        "families": int(df["family"].nunique()),
        "kinds": int(df["kind"].nunique()),
        "per_split": {k: int(v) for k, v in df["split"].value_counts().sort_index().items()},
        "largest_dim_cm": [round(100 * float(df[["size_x", "size_y", "size_z"]].max(axis=1).min()), 1),
                           round(100 * float(df[["size_x", "size_y", "size_z"]].max(axis=1).max()), 1)],
        "mass_g": [round(1000 * float(df["mass_kg"].min()), 1), round(1000 * float(df["mass_kg"].max()), 1)],
        "friction": [round(float(df["friction"].min()), 3), round(float(df["friction"].max()), 3)],
    }
    out(SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

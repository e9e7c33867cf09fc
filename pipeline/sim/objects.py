"""The object catalog: procedurally generated household-like objects with splits, stored as parquet.

`make_catalog` draws every object from the kinds in object_kinds.py, deterministically from the seed;
the `objects` stage saves it with `save_catalog` and every later stage reads it with `load_catalog`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.config import ObjectsConfig
from pipeline.errors import DatasetError, UnknownNameError
from pipeline.seeding import rng
from pipeline.sim.object_geometry import FAMILY_BUILDERS, extents, primitives, total_volume
from pipeline.sim.object_kinds import KINDS, PALETTE, PROCEDURAL_KINDS, KindSpec

# ---------------------------------------------------------------- graspability rules (tighten here)
# Every object must be graspable from a tabletop by a human-sized five-finger hand (palm ~9 cm wide,
# fingers ~9 cm long): the grasp check lifts >= 90% of the catalog 10 cm and holds it 2 s.
GRASP_WIDTH_RANGE_M = (0.025, 0.08)  # smallest horizontal extent in the resting pose
HEAVY_MASS_KG = 0.30  # above this an object is "heavy" ...
HEAVY_MIN_GRASP_WIDTH_M = 0.05  # ... and must be at least this wide (a heavier narrow object is capped)
HEAVY_MIN_FRICTION = 0.7  # ... and at least this grippy
LIGHT_MASS_KG = 0.06  # below this any friction in objects.friction_range is allowed
MIN_FRICTION = 0.5  # objects between LIGHT_MASS_KG and HEAVY_MASS_KG
DENSITY_RANGE_KG_M3 = (100.0, 1500.0)  # mass / outer volume, after clipping to objects.mass_range_kg
UNSEEN_NOVEL_FRACTION = 0.6  # share of unseen objects whose kind never appears in training
MAX_SAMPLE_TRIES = 200  # rejection sampling of one object's dimensions

CATALOG_SCHEMA_VERSION = 1
SCHEMA_METADATA_KEY = b"dexcopilot.catalog_schema_version"
SPLITS = ("hand_train", "arm_train", "unseen")
PROCEDURAL = "procedural"  # base_data's shapes outside the catalog (make_procedural): never in the catalog file
CATALOG_COLUMNS = (
    "name", "kind", "family", "colour", "rgba", "size_x", "size_y", "size_z",
    "geometry", "mass_kg", "friction", "split",
)  # fmt: skip
_STR_COLUMNS = ("name", "kind", "family", "colour", "geometry", "split")
_FLOAT_COLUMNS = ("size_x", "size_y", "size_z", "mass_kg", "friction")
_TOL = 1e-6


class CatalogError(DatasetError):
    """The object catalog cannot be made or fails validation."""


def friction_floor(mass_kg: float, cfg: ObjectsConfig) -> float:
    """The lowest sliding friction an object of `mass_kg` may have under the graspability rules."""
    if mass_kg > HEAVY_MASS_KG:
        return HEAVY_MIN_FRICTION
    return cfg.friction_range[0] if mass_kg < LIGHT_MASS_KG else MIN_FRICTION


# ---------------------------------------------------------------- generation


def make_catalog(cfg: ObjectsConfig, seed: int) -> pd.DataFrame:
    """The catalog as a DataFrame with CATALOG_COLUMNS, one row per object, identical for equal seeds.

    arm_train draws from household kinds, hand_train from household and hand kinds; unseen takes
    UNSEEN_NOVEL_FRACTION of its objects from novel kinds (unseen-only families first) and the rest as
    new colour and size variants of training kinds. Names ("colour kind") are unique over the catalog.
    """
    gen = rng(seed, "objects")
    used: dict[str, set[str]] = defaultdict(set)  # kind -> colours already named

    def pool(*pools: str) -> list[KindSpec]:
        kinds = [k for k in KINDS if k.pool in pools]
        return [kinds[i] for i in gen.permutation(len(kinds))]

    novel = pool("novel")
    train_families = {k.family for k in KINDS if k.pool != "novel"}
    novel = [k for k in novel if k.family not in train_families] + [k for k in novel if k.family in train_families]
    n_novel = math.ceil(cfg.n_unseen * UNSEEN_NOVEL_FRACTION)
    rows = (
        _take(pool("household"), cfg.n_arm_train, "arm_train", cfg, gen, used)
        + _take(pool("household", "hand"), cfg.n_hand_train, "hand_train", cfg, gen, used)
        + _take(novel, n_novel, "unseen", cfg, gen, used)
        + _take(pool("household", "hand"), cfg.n_unseen - n_novel, "unseen", cfg, gen, used)
    )
    df = pd.DataFrame(rows, columns=list(CATALOG_COLUMNS))
    df["_order"] = df["split"].map(SPLITS.index)
    return df.sort_values(["_order", "family", "kind", "name"]).drop(columns="_order").reset_index(drop=True)


def _take(
    kinds: list[KindSpec], n: int, split: str, cfg: ObjectsConfig, gen: np.random.Generator, used: dict[str, set[str]]
) -> list[dict[str, Any]]:
    """n objects for `split`, cycling through `kinds` and skipping kinds whose colours are all named."""
    rows: list[dict[str, Any]] = []
    i = misses = 0
    while len(rows) < n:
        spec = kinds[i % len(kinds)]
        i += 1
        free = [c for c in spec.colours if c not in used[spec.kind]]
        if not free:
            misses += 1
            if misses >= len(kinds):
                raise CatalogError(
                    f"split {split!r}: every colour of its {len(kinds)} kinds is taken after {len(rows)} of {n} "
                    "objects; add kinds or colours in pipeline/sim/object_kinds.py or lower the split size"
                )
            continue
        misses = 0
        colour = free[int(gen.integers(len(free)))]
        used[spec.kind].add(colour)
        rows.append(_sample_object(spec, colour, split, cfg, gen))
    return rows


def _sample_object(
    spec: KindSpec, colour: str, split: str, cfg: ObjectsConfig, gen: np.random.Generator
) -> dict[str, Any]:
    """One catalog row: dimensions by rejection sampling, then mass from density, then friction."""
    for _ in range(MAX_SAMPLE_TRIES):
        geom: dict[str, Any] = {k: round(float(gen.uniform(lo, hi)), 4) for k, (lo, hi) in spec.dims.items()}
        geom.update({dst: geom[src] for dst, src in spec.same.items()})
        geom.update(spec.fixed)
        prims = primitives(spec.family, geom)
        size = extents(prims)
        width = min(size[0], size[1])
        fits_size = cfg.size_range_m[0] <= max(size) <= cfg.size_range_m[1]
        if fits_size and GRASP_WIDTH_RANGE_M[0] <= width <= GRASP_WIDTH_RANGE_M[1]:
            break
    else:
        raise CatalogError(
            f"kind {spec.kind!r}: no draw of its dims {spec.dims} in {MAX_SAMPLE_TRIES} tries fits objects."
            f"size_range_m {cfg.size_range_m} and GRASP_WIDTH_RANGE_M {GRASP_WIDTH_RANGE_M}; fix its ranges"
        )
    mass = float(np.clip(gen.uniform(*spec.density) * total_volume(prims), *cfg.mass_range_kg))
    if mass > HEAVY_MASS_KG and width < HEAVY_MIN_GRASP_WIDTH_M:
        mass = HEAVY_MASS_KG
    mass = round(mass, 4)
    friction = max(float(gen.uniform(*spec.friction)), friction_floor(mass, cfg))
    friction = round(float(np.clip(friction, *cfg.friction_range)), 2)
    return {
        "name": f"{colour} {spec.kind}", "kind": spec.kind, "family": spec.family, "colour": colour,
        "rgba": tuple(PALETTE[colour]), "size_x": size[0], "size_y": size[1], "size_z": size[2],
        "geometry": json.dumps(geom, sort_keys=True), "mass_kg": mass, "friction": friction, "split": split,
    }  # fmt: skip


def make_procedural(cfg: ObjectsConfig, n: int, seed: int) -> pd.DataFrame:
    """`n` plain shapes outside the catalog (PROCEDURAL_KINDS in turn, random colours and dims within
    the catalog's graspability rules), split "procedural", named "<colour> <kind> <k>" ("red block 07")."""
    gen = rng(seed, "procedural_objects")
    rows = []
    for i in range(n):
        spec = PROCEDURAL_KINDS[i % len(PROCEDURAL_KINDS)]
        colour = spec.colours[int(gen.integers(len(spec.colours)))]
        rows.append(_sample_object(dataclasses.replace(spec, kind=f"{spec.kind} {i:02d}"), colour, PROCEDURAL, cfg, gen))
    return pd.DataFrame(rows, columns=list(CATALOG_COLUMNS))


def spoken_name(row: Any) -> str:
    """How an instruction names an object: its catalog name, a procedural shape's without its number."""
    name = str(row["name"])
    return name.rsplit(" ", 1)[0] if row["split"] == PROCEDURAL else name


# ---------------------------------------------------------------- storage


def save_catalog(df: pd.DataFrame, path: str | Path) -> None:
    """Validate `df` and write it to `path` as parquet, columns in CATALOG_COLUMNS order."""
    path = Path(path)
    validate_frame(df, str(path))
    table = pa.Table.from_pandas(df[list(CATALOG_COLUMNS)], preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[SCHEMA_METADATA_KEY] = str(CATALOG_SCHEMA_VERSION).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table.replace_schema_metadata(meta), path)


def load_catalog(path: str | Path, cfg: ObjectsConfig | None = None) -> Catalog:
    """Read and validate a catalog written by save_catalog (against `cfg`'s ranges and counts if given)."""
    path = Path(path)
    if not path.is_file():
        raise CatalogError(f"{path}: no object catalog here; run the `objects` stage (dvc repro objects)")
    table = pq.read_table(path)
    version = (table.schema.metadata or {}).get(SCHEMA_METADATA_KEY, b"?").decode()
    if version != str(CATALOG_SCHEMA_VERSION):
        raise CatalogError(
            f"{path}: catalog schema version {version}, this code reads {CATALOG_SCHEMA_VERSION}; rerun `objects`"
        )
    df = table.to_pandas()
    if "rgba" in df.columns:
        df["rgba"] = [tuple(float(v) for v in c) if c is not None else None for c in df["rgba"]]
    catalog = Catalog(df, str(path))
    catalog.validate(cfg)
    return catalog


def cached_catalog(path: str | Path) -> Catalog:
    """`load_catalog(path)`, read once per process while the file is unchanged (workers run many episodes)."""
    p = Path(path)
    if not p.is_file():
        return load_catalog(p)  # the clear "run the objects stage" error
    return _cached(str(p.resolve()), p.stat().st_mtime_ns)


@functools.lru_cache(maxsize=4)
def _cached(path: str, mtime_ns: int) -> Catalog:
    return load_catalog(path)


class Catalog:
    """A catalog table with lookups by object name and split. `df` has CATALOG_COLUMNS."""

    def __init__(self, df: pd.DataFrame, source: str = "<in-memory catalog>") -> None:
        self.df = df.reset_index(drop=True)
        self.source = source
        self._index = {str(n): i for i, n in enumerate(self.df.get("name", ()))}

    def __len__(self) -> int:
        return len(self.df)

    def names(self, split: str | None = None) -> list[str]:
        """Object names in table order, of one split or all."""
        return list((self.df if split is None else self.split(split).df)["name"])

    def row(self, name: str) -> pd.Series:
        """The catalog row of object `name` (accepted by object_geometry.add_object)."""
        if name not in self._index:
            raise UnknownNameError("object", name, list(self._index))
        return self.df.iloc[self._index[name]]

    def split(self, split: str) -> Catalog:
        """The objects of one split (hand_train, arm_train or unseen) as a Catalog."""
        if split not in (*SPLITS, PROCEDURAL):
            raise UnknownNameError("split", split, (*SPLITS, PROCEDURAL))
        return Catalog(self.df[self.df["split"] == split], f"{self.source} [{split}]")

    def validate(self, cfg: ObjectsConfig | None = None) -> None:
        """Raise CatalogError naming the source and column of every problem found."""
        validate_frame(self.df, self.source, cfg)


# ---------------------------------------------------------------- validation


def validate_frame(df: pd.DataFrame, source: str, cfg: ObjectsConfig | None = None) -> None:
    """Check schema, names, geometry and the graspability rules; with `cfg`, also its ranges and counts.

    Raises CatalogError listing every problem as "<source>: column '<col>': <what> (rows: ...)".
    """
    problems: list[str] = []

    def bad(col: str, what: str, mask: Any = None) -> None:
        rows = "" if mask is None else " (rows: " + ", ".join(repr(n) for n in df.loc[mask, "name"][:5]) + ")"
        problems.append(f"{source}: column '{col}': {what}{rows}")

    missing = [c for c in CATALOG_COLUMNS if c not in df.columns]
    extra = [c for c in df.columns if c not in CATALOG_COLUMNS]
    if missing or extra:
        raise CatalogError(f"{source}: columns missing {missing}, unexpected {extra}; expected {list(CATALOG_COLUMNS)}")
    for col in CATALOG_COLUMNS:
        if df[col].isna().any():
            bad(col, "has missing values", df[col].isna())
    for col in _STR_COLUMNS:
        if not all(isinstance(v, str) for v in df[col]):
            bad(col, "must hold strings")
    for col in _FLOAT_COLUMNS:
        if not pd.api.types.is_float_dtype(df[col]) or not np.isfinite(df[col]).all():
            bad(col, f"must hold finite floats, dtype is {df[col].dtype}")
    if problems:
        raise CatalogError("\n".join(problems))

    names = df["name"]
    if names.duplicated().any():
        bad("name", "names must be unique", names.duplicated(keep=False))
    if (names != df["colour"] + " " + df["kind"]).any() or (names != names.str.lower()).any():
        bad("name", "must be the lowercase 'colour kind'", (names != df["colour"] + " " + df["kind"]))
    for col, known in (("split", (*SPLITS, PROCEDURAL)), ("colour", tuple(PALETTE)), ("family", tuple(FAMILY_BUILDERS))):
        unknown = ~df[col].isin(known)
        if unknown.any():
            bad(col, f"unknown values {sorted(set(df.loc[unknown, col]))}; known: {list(known)}", unknown)
    rgba_ok = [len(c) == 4 and all(0.0 <= float(v) <= 1.0 for v in c) for c in df["rgba"]]
    if not all(rgba_ok):
        bad("rgba", "must be 4 floats in [0, 1]", ~np.asarray(rgba_ok))
    if problems:
        raise CatalogError("\n".join(problems))

    size = df[["size_x", "size_y", "size_z"]].to_numpy()
    derived, volume = np.zeros_like(size), np.zeros(len(df))
    for i, (family, geometry) in enumerate(zip(df["family"], df["geometry"], strict=True)):
        try:
            prims = primitives(family, geometry)
        except (ValueError, KeyError, TypeError) as e:
            bad("geometry", f"cannot build a {family} from {geometry!r}: {e!r}", df.index == df.index[i])
            continue
        derived[i], volume[i] = extents(prims), total_volume(prims)
    off = np.abs(derived - size).max(axis=1) > _TOL
    if off.any():
        bad("size_x", "size_x/size_y/size_z differ from the bounding box of `geometry`", off)
    width, mass, friction = size[:, :2].min(axis=1), df["mass_kg"].to_numpy(), df["friction"].to_numpy()
    checks = [
        ("size_x", f"grasp width min(size_x, size_y) outside GRASP_WIDTH_RANGE_M {GRASP_WIDTH_RANGE_M}",
         (width < GRASP_WIDTH_RANGE_M[0] - _TOL) | (width > GRASP_WIDTH_RANGE_M[1] + _TOL)),
        ("mass_kg", f"heavier than {HEAVY_MASS_KG} kg but narrower than {HEAVY_MIN_GRASP_WIDTH_M} m",
         (mass > HEAVY_MASS_KG) & (width < HEAVY_MIN_GRASP_WIDTH_M - _TOL)),
        ("friction", f"below MIN_FRICTION {MIN_FRICTION} (or HEAVY_MIN_FRICTION {HEAVY_MIN_FRICTION}) for its mass",
         ((mass >= LIGHT_MASS_KG) & (friction < MIN_FRICTION - _TOL))
         | ((mass > HEAVY_MASS_KG) & (friction < HEAVY_MIN_FRICTION - _TOL))),
        ("mass_kg", f"density mass/volume outside DENSITY_RANGE_KG_M3 {DENSITY_RANGE_KG_M3}",
         (volume > 0) & ((mass < DENSITY_RANGE_KG_M3[0] * volume * 0.99) | (mass > DENSITY_RANGE_KG_M3[1] * volume * 1.01))),
    ]  # fmt: skip
    if cfg is not None:
        largest = size.max(axis=1)
        for col, values, (lo, hi), key in (
            ("size_x", largest, cfg.size_range_m, "size_range_m (largest extent)"),
            ("mass_kg", mass, cfg.mass_range_kg, "mass_range_kg"),
            ("friction", friction, cfg.friction_range, "friction_range"),
        ):
            checks.append((col, f"outside objects.{key} [{lo}, {hi}]", (values < lo - _TOL) | (values > hi + _TOL)))
        for split, n in zip(SPLITS, (cfg.n_hand_train, cfg.n_arm_train, cfg.n_unseen), strict=True):
            if (got := int((df["split"] == split).sum())) != n:
                bad("split", f"{got} {split} objects, objects.n_{split} asks for {n}")
    for col, what, mask in checks:
        if np.any(mask):
            bad(col, what, mask)
    if problems:
        raise CatalogError("\n".join(problems))


def catalog_summary(catalog: Catalog) -> dict[str, Any]:
    """Counts and ranges of a catalog, for the `objects` stage's report."""
    df = catalog.df
    largest = df[["size_x", "size_y", "size_z"]].max(axis=1)
    return {
        "objects": len(catalog),
        "families": int(df["family"].nunique()),
        "kinds": int(df["kind"].nunique()),
        "per_split": {k: int(v) for k, v in df["split"].value_counts().sort_index().items()},
        "largest_dim_cm": [round(100 * float(largest.min()), 1), round(100 * float(largest.max()), 1)],
        "mass_g": [round(1000 * float(df["mass_kg"].min()), 1), round(1000 * float(df["mass_kg"].max()), 1)],
        "friction": [round(float(df["friction"].min()), 3), round(float(df["friction"].max()), 3)],
    }

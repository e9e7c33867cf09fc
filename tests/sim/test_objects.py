"""The object catalog: splits, names, ranges, determinism, storage, and every object in MuJoCo."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pytest

from pipeline.config import ObjectsConfig
from pipeline.errors import UnknownNameError
from pipeline.sim import objects as O
from pipeline.sim.object_geometry import OBJECT_CONTACT, add_object, grasp_width, rest_height
from pipeline.sim.object_kinds import KINDS_BY_NAME

CFG = ObjectsConfig()


@pytest.fixture(scope="module")
def catalog() -> O.Catalog:
    return O.Catalog(O.make_catalog(CFG, seed=0))


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory, catalog: O.Catalog) -> Path:
    path = tmp_path_factory.mktemp("objects") / "catalog.parquet"
    O.save_catalog(catalog.df, path)
    return path


def test_splits_names_and_families(catalog: O.Catalog) -> None:
    df = catalog.df
    assert len(df) >= 110 and list(df.columns) == list(O.CATALOG_COLUMNS)
    assert df["split"].value_counts().to_dict() == {"hand_train": 60, "arm_train": 20, "unseen": 30}
    assert df["family"].nunique() >= 8
    assert df["name"].is_unique
    assert all(n == f"{c} {k}" and n == n.lower() for n, c, k in zip(df["name"], df["colour"], df["kind"], strict=True))
    assert {KINDS_BY_NAME[k].pool for k in catalog.split("arm_train").df["kind"]} == {"household"}
    catalog.validate(CFG)


def test_unseen_holds_new_kinds_families_and_variants(catalog: O.Catalog) -> None:
    train = pd.concat([catalog.split("hand_train").df, catalog.split("arm_train").df])
    unseen = catalog.split("unseen").df
    new_kind = ~unseen["kind"].isin(train["kind"])
    assert new_kind.sum() >= 0.5 * len(unseen)  # most unseen objects are kinds never trained on
    assert (~new_kind).sum() >= 5  # and some are new variants of trained kinds
    assert set(unseen["family"]) - set(train["family"])  # shape families never trained on


def test_ranges_span_the_task_and_obey_grasp_rules(catalog: O.Catalog) -> None:
    df = catalog.df
    largest = df[["size_x", "size_y", "size_z"]].max(axis=1)
    assert largest.min() <= 0.045 and largest.max() >= 0.11 and largest.between(*CFG.size_range_m).all()
    assert df["mass_kg"].min() <= 0.03 and df["mass_kg"].max() >= 0.4
    assert df["mass_kg"].between(*CFG.mass_range_kg).all()
    assert df["friction"].min() <= 0.5 and df["friction"].max() >= 1.1
    assert df["friction"].between(*CFG.friction_range).all()
    widths = np.array([grasp_width(r) for _, r in df.iterrows()])
    assert ((widths >= O.GRASP_WIDTH_RANGE_M[0]) & (widths <= O.GRASP_WIDTH_RANGE_M[1])).all()
    heavy = df["mass_kg"] > O.HEAVY_MASS_KG
    assert heavy.any()
    assert (widths[heavy] >= O.HEAVY_MIN_GRASP_WIDTH_M).all()
    assert (df.loc[heavy, "friction"] >= O.HEAVY_MIN_FRICTION).all()
    assert (df.loc[df["mass_kg"] >= O.LIGHT_MASS_KG, "friction"] >= O.MIN_FRICTION).all()


def test_deterministic_from_seed() -> None:
    a, b, c = O.make_catalog(CFG, 7), O.make_catalog(CFG, 7), O.make_catalog(CFG, 8)
    pd.testing.assert_frame_equal(a, b)
    assert not a.equals(c)
    assert set(a["name"]) != set(c["name"])


def test_split_sizes_follow_config() -> None:
    cfg = ObjectsConfig(n_hand_train=12, n_arm_train=5, n_unseen=7)
    cat = O.Catalog(O.make_catalog(cfg, 0))
    assert [len(cat.names(s)) for s in O.SPLITS] == [12, 5, 7]
    cat.validate(cfg)
    with pytest.raises(O.CatalogError, match="n_hand_train asks for 60"):
        cat.validate(CFG)
    with pytest.raises(O.CatalogError, match="every colour of its"):
        O.make_catalog(ObjectsConfig(n_arm_train=200), 0)


def test_parquet_round_trip(catalog: O.Catalog, saved: Path) -> None:
    loaded = O.load_catalog(saved, CFG)
    pd.testing.assert_frame_equal(loaded.df, catalog.df)
    assert loaded.names("unseen") == catalog.names("unseen")
    row = loaded.row(loaded.names()[0])
    assert len(row["rgba"]) == 4 and isinstance(row["mass_kg"], float)


def test_unknown_names_are_clear_errors(catalog: O.Catalog) -> None:
    with pytest.raises(UnknownNameError, match="unknown object 'purple unicorn'") as err:
        catalog.row("purple unicorn")
    assert err.value.known == catalog.names()
    with pytest.raises(UnknownNameError, match="unknown split 'test'.*hand_train"):
        catalog.split("test")


def test_validation_names_file_column_and_row(catalog: O.Catalog, saved: Path, tmp_path: Path) -> None:
    bad = catalog.df.copy()
    name = bad.loc[3, "name"]
    bad.loc[3, "mass_kg"] = 0.9
    with pytest.raises(O.CatalogError, match=rf"{re.escape(str(tmp_path))}.*column 'mass_kg'.*{re.escape(name)}"):
        O.save_catalog(bad, tmp_path / "bad.parquet")
    with pytest.raises(O.CatalogError, match=r"column 'geometry'|column 'size_x'"):
        O.Catalog(bad.assign(geometry='{"radius": 0.5}')).validate()
    with pytest.raises(O.CatalogError, match="columns missing \\['friction'\\]"):
        O.Catalog(catalog.df.drop(columns="friction")).validate()
    with pytest.raises(O.CatalogError, match="run the `objects` stage"):
        O.load_catalog(tmp_path / "missing.parquet")


def _drop_on_floor(row: pd.Series) -> tuple[mujoco.MjModel, mujoco.MjData, int]:
    """Object in its default pose 5 mm above a floor, after 0.5 s of the project's solver settings."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    add_object(spec, row, name="obj", pos=[0.0, 0.0, rest_height(row) + 0.005])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=250)
    return model, data, model.body("obj").id


def test_every_object_rests_on_the_floor(catalog: O.Catalog) -> None:
    failures = []
    for name in catalog.names():
        row = catalog.row(name)
        model, data, body = _drop_on_floor(row)
        z, h = data.xpos[body, 2], rest_height(row)
        tilt_deg = np.degrees(np.arccos(np.clip(data.xmat[body, 8], -1.0, 1.0)))
        mass = model.body_subtreemass[body]
        if not (abs(z - h) < 1e-3 and tilt_deg < 1.0 and np.abs(data.qvel).max() < 0.05):
            failures.append(f"{name}: z {z:.4f} vs rest {h:.4f}, tilt {tilt_deg:.2f} deg")
        if abs(mass - row["mass_kg"]) > 0.01 * row["mass_kg"]:
            failures.append(f"{name}: body mass {mass:.4f} kg vs catalog {row['mass_kg']:.4f}")
        assert abs(h - row["size_z"] / 2) < 1e-9  # origin at the bounding-box centre
    assert not failures, "\n".join(failures)


def test_geoms_carry_contact_constants_and_names(catalog: O.Catalog) -> None:
    row = catalog.row(catalog.split("arm_train").names()[0])
    model, _, body = _drop_on_floor(row)
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    assert geoms and all(model.geom(g).name.startswith("obj_") for g in geoms)
    for g in geoms:
        assert model.geom_condim[g] == OBJECT_CONTACT["condim"]
        assert model.geom_priority[g] == OBJECT_CONTACT["priority"]
        np.testing.assert_allclose(model.geom_friction[g], [row["friction"], 0.01, 0.0001])
        np.testing.assert_allclose(model.geom_solref[g], OBJECT_CONTACT["solref"])
        np.testing.assert_allclose(model.geom_solimp[g, :3], OBJECT_CONTACT["solimp"])
        np.testing.assert_allclose(model.geom_rgba[g], row["rgba"], atol=1e-6)
    assert model.jnt_type[model.body_jntadr[body]] == mujoco.mjtJoint.mjJNT_FREE

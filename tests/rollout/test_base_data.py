"""base_data: the pretraining corpus's plan (embodiments, objects from hand_train and procedural shapes
only, instructions from templates, seeded) and one episode of each mode in its own schema."""

from __future__ import annotations

from dataclasses import replace

import pytest

from pipeline import paths
from pipeline.config import BaseDataConfig, Params
from pipeline.errors import ConfigError
from pipeline.rollout.base_data import TEMPLATES, base_catalog, base_episode, plan_base_data, schema_of
from pipeline.sim.objects import PROCEDURAL, save_catalog
from pipeline.teleop.mapping import MappingLimits


@pytest.fixture(scope="module")
def base(catalog):
    return base_catalog(Params(), catalog)


def test_plan_covers_every_embodiment_with_corpus_objects_only(base, catalog):
    params = Params()
    plan = plan_base_data(params, base)
    assert list(plan) == paths.base_embodiments(params.base_data) == ["handheld_xhand", "arm_xhand", "handheld_coupled6"]
    assert [len(v) for v in plan.values()] == [200, 100, 100]
    allowed = set(catalog.names("hand_train")) | set(base.names(PROCEDURAL))
    used = {o for specs in plan.values() for s in specs for o in s.objects}
    assert used <= allowed and not used & (set(catalog.names("arm_train")) | set(catalog.names("unseen")))
    targets = [s.objects[0] for specs in plan.values() for s in specs]
    shapes = sum(base.row(t)["split"] == PROCEDURAL for t in targets) / len(targets)
    assert 0.2 < shapes < 0.4  # procedural_fraction 0.3
    for specs in plan.values():
        assert all(any(s.task == t.format(s.task.split(" the ", 1)[1].split(" and ")[0].removesuffix(" in the target region")
                       .removesuffix(" to the target region").removesuffix(" on the target")) for t in TEMPLATES[s.mode]) for s in specs)  # fmt: skip
    arm = plan["arm_xhand"]
    assert {s.placement for s in arm} == {"default", "corner", "orientation"} and all(len(s.objects) <= 4 for s in arm)
    assert len({s.seed for specs in plan.values() for s in specs}) == 400
    assert plan_base_data(params, base_catalog(params, base)) == plan  # deterministic from the seed


def test_procedural_names_are_spoken_without_their_number(base):
    plan = plan_base_data(Params(), base)
    shape = next(s for specs in plan.values() for s in specs if base.row(s.objects[0])["split"] == PROCEDURAL)
    assert shape.objects[0].rsplit(" ", 1)[1].isdigit() and not shape.task.split()[-1].isdigit()


def test_counts_per_hand_are_checked():
    with pytest.raises(ConfigError, match="base_data.arm_episodes"):
        BaseDataConfig(hands=("xhand",), handheld_episodes=(3,), arm_episodes=(1, 2))


@pytest.mark.parametrize("name", ["handheld_coupled6", "arm_xhand"])
def test_an_episode_records_its_schema(tmp_path, monkeypatch, base, name):
    monkeypatch.chdir(tmp_path)
    params = Params()
    save_catalog(base.df, paths.BASE_OBJECTS)
    spec = plan_base_data(params, base)[name][0]
    spec = replace(spec, objects=spec.objects[:1])
    meta, frames = base_episode(replace(params.sim, image_height=48, image_width=64), paths.BASE_OBJECTS,
                                MappingLimits.from_config(params.teleop), 12.0, spec)  # fmt: skip
    schema = schema_of(replace(params.sim, image_height=48, image_width=64), spec.mode, spec.hand)
    schema.check_frames(frames, name)
    assert meta.source == "controller" and meta.params["mode"] == spec.mode and meta.task == spec.task

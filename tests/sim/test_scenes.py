"""Scene registry: layouts without overlap, corner and orientation variations, clear errors."""

import numpy as np
import pytest

from pipeline.errors import UnknownNameError
from pipeline.sim.scenes import CORNER_OFFSET, SCENES, make_scene, resting_pose
from pipeline.sim.world import WORKSPACE_CENTER


def _rows(catalog, n, split="hand_train"):
    return [(name, catalog.row(name)) for name in catalog.names(split)[:n]]


def test_registry_has_the_paper_scenes():
    assert {"single", "clutter", "pick_place"} <= set(SCENES)


def test_clutter_objects_do_not_overlap(catalog):
    for seed in range(5):
        layout = make_scene("clutter", np.random.default_rng(seed), _rows(catalog, 6))
        assert len(layout.objects) >= 4
        for i, a in enumerate(layout.objects):
            for b in layout.objects[i + 1:]:
                ra = 0.5 * np.hypot(a.row["size_x"], a.row["size_y"])
                rb = 0.5 * np.hypot(b.row["size_x"], b.row["size_y"])
                assert np.hypot(a.pos[0] - b.pos[0], a.pos[1] - b.pos[1]) > ra + rb


def test_corner_placement_puts_the_target_in_a_corner(catalog):
    layout = make_scene("single", np.random.default_rng(0), _rows(catalog, 1), "corner")
    x, y, _ = layout.objects[0].pos
    assert abs(abs(x - WORKSPACE_CENTER[0]) - CORNER_OFFSET[0]) < 1e-9
    assert abs(abs(y - WORKSPACE_CENTER[1]) - CORNER_OFFSET[1]) < 1e-9


def test_orientation_placement_tips_objects_and_rests_them_on_the_table(catalog):
    tipped = 0
    for seed in range(10):
        (obj,) = make_scene("single", np.random.default_rng(seed), _rows(catalog, 5, "arm_train")[seed % 5:seed % 5 + 1], "orientation").objects
        up = np.array([1 - 2 * (obj.quat[1] ** 2 + obj.quat[2] ** 2)])  # R[2, 2]: how much body z stays up
        tipped += int(abs(up[0]) < 0.9)
        assert obj.pos[2] == pytest.approx(resting_pose(obj.row, obj.quat) + 0.001)
    assert tipped >= 5


def test_pick_place_region_is_apart_from_the_objects(catalog):
    for seed in range(5):
        layout = make_scene("pick_place", np.random.default_rng(seed), _rows(catalog, 2, "arm_train"))
        x, y, h = layout.target_region
        for o in layout.objects:
            assert np.sign(o.pos[1] - WORKSPACE_CENTER[1]) != np.sign(y - WORKSPACE_CENTER[1])


def test_scene_errors(catalog):
    with pytest.raises(UnknownNameError, match="unknown scene 'kitchen'"):
        make_scene("kitchen", np.random.default_rng(0), _rows(catalog, 1))
    with pytest.raises(ValueError, match="scene 'single' takes 1..1 objects, got 2"):
        make_scene("single", np.random.default_rng(0), _rows(catalog, 2))


def test_a_target_side_puts_the_region_there_and_changes_nothing_else(catalog):
    rows = _rows(catalog, 1, "arm_train")
    for seed in range(12):
        drawn = make_scene("pick_place", np.random.default_rng(seed), rows)
        for side in (1, -1):
            forced = make_scene("pick_place", np.random.default_rng(seed), rows, target_side=side)
            assert np.sign(forced.target_region[1] - 0.0) == -side  # +1: the region at world -y
            assert np.sign(forced.objects[0].pos[1]) == side  # the object on the other side
            if np.sign(drawn.target_region[1]) == -side:
                assert forced == drawn  # the side it would have drawn: the very same layout
    with pytest.raises(ValueError, match="target_side"):
        make_scene("pick_place", np.random.default_rng(0), rows, target_side=2)

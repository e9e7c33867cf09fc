"""Scene registry: how objects (and a target region) are laid out on the table for an episode.

Every scene is a function (rng, objects, placement) -> SceneLayout registered by name; the env and
every protocol ask the registry, so adding a scene never touches them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.errors import UnknownNameError
from pipeline.sim.object_geometry import Primitive, primitives
from pipeline.sim.physics import matrix_from_quat, quat_from_axis_angle, quat_mul
from pipeline.sim.world import WORKSPACE_CENTER, PlacedObject

PLACEMENTS = ("default", "corner", "orientation")
WORKSPACE_HALF = (0.09, 0.12)  # x, y half extents of where objects go, m
CORNER_OFFSET = (0.08, 0.15)  # a far corner of the reachable workspace, m from its centre
TARGET_HALF = 0.06  # pick-and-place target region half size, m
MIN_SEPARATION = 0.015  # clearance between object footprints in clutter, m


@dataclass(frozen=True)
class SceneLayout:
    objects: tuple[PlacedObject, ...]  # objects[0] is the target object
    target_region: tuple[float, float, float] | None = None  # x, y, half-size


# (rng, objects, placement, target_side) -> layout; target_side (+1 / -1: which side of the workspace the
# target region lies on, None: drawn) matters only to scenes with a target region
SceneFn = Callable[[np.random.Generator, Sequence[tuple[str, object]], str, float | None], SceneLayout]
SCENES: dict[str, SceneFn] = {}
SCENE_OBJECT_COUNT: dict[str, tuple[int, int]] = {}  # scene -> (min, max) number of objects


def register(name: str, n_objects: tuple[int, int]) -> Callable[[SceneFn], SceneFn]:
    def deco(fn: SceneFn) -> SceneFn:
        SCENES[name] = fn
        SCENE_OBJECT_COUNT[name] = n_objects
        return fn

    return deco


def make_scene(
    name: str, rng: np.random.Generator, objects: Sequence[tuple[str, object]], placement: str = "default", target_side: float | None = None,
) -> SceneLayout:  # fmt: skip
    """Lay out `objects` ((name, catalog row) pairs, the first is the target) for scene `name`; `target_side`
    (+1 / -1) puts a target region on that side of the workspace (None: the scene draws it)."""
    if target_side is not None and target_side not in (-1, 1):
        raise ValueError(f"target_side must be +1, -1 or None, got {target_side!r}")
    if name not in SCENES:
        raise UnknownNameError("scene", name, sorted(SCENES))
    if placement not in PLACEMENTS:
        raise UnknownNameError("placement", placement, PLACEMENTS)
    lo, hi = SCENE_OBJECT_COUNT[name]
    if not lo <= len(objects) <= hi:
        raise ValueError(f"scene {name!r} takes {lo}..{hi} objects, got {len(objects)}")
    return SCENES[name](rng, objects, placement, target_side)


def resting_pose(row: object, quat: Sequence[float]) -> float:
    """Height of the body origin when the object rests on z = 0 in orientation `quat`, m."""
    R = matrix_from_quat(quat)
    lowest = np.inf
    for p in primitives(row["family"], row["geometry"]):  # type: ignore[index]
        rotated = Primitive(p.part, p.type, p.size, (0.0, 0.0, 0.0), tuple(quat_mul(quat, p.quat)))
        lowest = min(lowest, float((R @ np.asarray(p.pos))[2] - rotated.half_extent()[2]))
    return -lowest


def _orientation(rng: np.random.Generator, placement: str) -> np.ndarray:
    yaw = quat_from_axis_angle((0, 0, 1), rng.uniform(-np.pi, np.pi))
    if placement != "orientation":
        return np.asarray(yaw)
    # unusual orientations: tipped onto a side, or tilted far from the default pose
    axis = (1.0, 0.0, 0.0) if rng.random() < 0.5 else (0.0, 1.0, 0.0)
    tip = quat_from_axis_angle(axis, rng.choice([np.pi / 2, -np.pi / 2, np.pi]))
    return quat_mul(yaw, tip)


def _place(name: str, row: object, xy: Sequence[float], quat: np.ndarray) -> PlacedObject:
    z = resting_pose(row, quat) + 0.001
    return PlacedObject(name, row, (float(xy[0]), float(xy[1]), z), tuple(float(v) for v in quat))


def _target_xy(rng: np.random.Generator, placement: str) -> np.ndarray:
    cx, cy = WORKSPACE_CENTER
    if placement == "corner":
        sx, sy = rng.choice([-1, 1], size=2)
        return np.array([cx + sx * CORNER_OFFSET[0], cy + sy * CORNER_OFFSET[1]])
    return np.array([cx, cy]) + rng.uniform(-1, 1, 2) * np.array(WORKSPACE_HALF) * 0.5


def _footprint(row: object) -> float:
    return 0.5 * float(np.hypot(row["size_x"], row["size_y"]))  # type: ignore[index]


@register("single", (1, 1))
def single(rng: np.random.Generator, objects: Sequence[tuple[str, object]], placement: str, target_side: float | None = None) -> SceneLayout:
    (name, row), = objects
    return SceneLayout((_place(name, row, _target_xy(rng, placement), _orientation(rng, placement)),))


@register("clutter", (2, 8))
def clutter(rng: np.random.Generator, objects: Sequence[tuple[str, object]], placement: str, target_side: float | None = None) -> SceneLayout:
    """The target plus distractors scattered around it without overlap (rejection sampling)."""
    cx, cy = WORKSPACE_CENTER
    placed: list[PlacedObject] = []
    centres: list[tuple[np.ndarray, float]] = []
    for i, (name, row) in enumerate(objects):
        r = _footprint(row)
        for _ in range(200):
            xy = _target_xy(rng, placement) if i == 0 else np.array([cx, cy]) + rng.uniform(-1, 1, 2) * np.array(WORKSPACE_HALF) * 1.6
            if all(np.linalg.norm(xy - c) > r + rc + MIN_SEPARATION for c, rc in centres):
                break
        else:
            continue  # no room left: the scene has fewer distractors
        centres.append((xy, r))
        placed.append(_place(name, row, xy, _orientation(rng, placement if i == 0 else "default")))
    return SceneLayout(tuple(placed))


@register("pick_place", (1, 4))
def pick_place(rng: np.random.Generator, objects: Sequence[tuple[str, object]], placement: str, target_side: float | None = None) -> SceneLayout:
    """The target object on one side of the workspace, the target region on the other (`target_side`:
    the region's, +1 = world -y; drawn when None, and drawn either way so the rest of the layout is the same)."""
    side = rng.choice([-1.0, 1.0])
    side = side if target_side is None else float(target_side)
    cx, cy = WORKSPACE_CENTER
    region = (cx + rng.uniform(-0.03, 0.03), cy - side * 0.13, TARGET_HALF)
    layout = clutter(rng, objects, placement) if len(objects) > 1 else single(rng, objects, placement)
    # move every object away from the region: mirror any that landed on its side
    moved = []
    for o in layout.objects:
        x, y, z = o.pos
        if np.sign(y - cy) == -side or abs(y - cy) < 0.03:
            y = cy + side * (abs(y - cy) + 0.05)
        moved.append(PlacedObject(o.name, o.row, (x, y, z), o.quat))
    return SceneLayout(tuple(moved), region)

"""Catalog rows -> MuJoCo bodies: each object family as a few primitive geoms, and its derived sizes.

Every family is built in a natural frame (resting on z = 0 in its default pose, z up) and then shifted
so the body origin is the centre of the object's bounding box. The same primitives give the catalog its
bounding box and volume, so the table and the simulated body cannot disagree.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np
import pandas as pd

from pipeline.errors import UnknownNameError

type Row = Mapping[str, Any] | pd.Series[Any]  # a catalog row: a DataFrame row or a plain mapping
Geometry = Mapping[str, Any]  # family-specific dimensions in metres (and a tool's head type)

# Contact parameters on every object geom (see reference/mujoco-sim-facts.md, "Grasp physics that held").
# priority 1: MuJoCo mixes the friction of two equal-priority geoms by taking the maximum, so against
# fingers with friction 1.0 the catalog's 0.4-1.2 range would be invisible; the higher priority makes
# the object's own friction govern its contacts with the hand and the table.
OBJECT_CONTACT: dict[str, Any] = {
    "condim": 4,
    "friction_torsional": 0.01,
    "friction_rolling": 0.0001,
    "solref": (0.004, 1.0),
    "solimp": (0.95, 0.99, 0.001),
    "priority": 1,
}

_Q_IDENTITY = (1.0, 0.0, 0.0, 0.0)
_S = math.sqrt(0.5)
_Q_Z_TO_X = (_S, 0.0, _S, 0.0)  # +90 deg about y: a cylinder/capsule axis (local z) along world x


@dataclass(frozen=True)
class Primitive:
    """One geom of an object, in the object's frame.

    `size` follows MuJoCo: box (half x, half y, half z); cylinder/capsule (radius, half length of the
    cylindrical part, along local z); sphere (radius,); ellipsoid (semi-axes x, y, z). Metres.
    """

    part: str
    type: str  # box | cylinder | capsule | sphere | ellipsoid
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = _Q_IDENTITY

    @property
    def volume(self) -> float:
        """Volume in m^3."""
        s = self.size
        if self.type == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.type == "cylinder":
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        if self.type == "capsule":
            return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.type == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]  # ellipsoid

    def half_extent(self) -> np.ndarray:
        """Half extents of this geom's world-axis-aligned bounding box, (3,) metres (exact)."""
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.asarray(self.quat, dtype=float))
        r = rot.reshape(3, 3)
        s = self.size
        if self.type == "box":
            return np.abs(r) @ np.asarray(s)
        if self.type == "ellipsoid":
            return np.sqrt((r * np.asarray(s)) ** 2 @ np.ones(3))
        if self.type == "sphere":
            return np.full(3, s[0])
        axis = np.abs(r[:, 2])
        if self.type == "cylinder":
            return axis * s[1] + s[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
        return axis * s[1] + s[0]  # capsule


def _segment(part: str, radius: float, a: Sequence[float], b: Sequence[float], kind: str = "capsule") -> Primitive:
    """A capsule or cylinder of `radius` whose axis runs from point a to point b (metres)."""
    pa, pb = np.asarray(a, float), np.asarray(b, float)
    d = pb - pa
    length = float(np.linalg.norm(d))
    quat = np.empty(4)
    mujoco.mju_quatZ2Vec(quat, d / length)
    c = (pa + pb) / 2.0
    q = tuple(float(v) for v in quat)
    return Primitive(
        part, kind, (radius, length / 2.0), (float(c[0]), float(c[1]), float(c[2])), (q[0], q[1], q[2], q[3])
    )


# ---------------------------------------------------------------- families (natural frame, bottom at z=0)


def _box(g: Geometry) -> list[Primitive]:
    return [Primitive("main", "box", (g["x"] / 2, g["y"] / 2, g["z"] / 2), (0.0, 0.0, g["z"] / 2))]


def _cylinder(g: Geometry) -> list[Primitive]:
    return [Primitive("main", "cylinder", (g["radius"], g["height"] / 2), (0.0, 0.0, g["height"] / 2))]


def _bottle(g: Geometry) -> list[Primitive]:
    bh, nh = g["body_height"], g["neck_height"]
    return [
        Primitive("main", "cylinder", (g["radius"], bh / 2), (0.0, 0.0, bh / 2)),
        Primitive("neck", "cylinder", (g["neck_radius"], nh / 2), (0.0, 0.0, bh + nh / 2)),
    ]


def _cup(g: Geometry) -> list[Primitive]:
    h, rh = g["height"], g["rim_height"]
    return [
        Primitive("main", "cylinder", (g["radius"], (h - rh) / 2), (0.0, 0.0, (h - rh) / 2)),
        Primitive("rim", "cylinder", (g["rim_radius"], rh / 2), (0.0, 0.0, h - rh / 2)),
    ]


def _mug(g: Geometry) -> list[Primitive]:
    r, h, hr = g["radius"], g["height"], g["handle_radius"]
    x_in, x_out = r - hr, r + g["handle_reach"]
    z_top, z_bot = h / 2 + g["handle_height"] / 2, h / 2 - g["handle_height"] / 2
    return [
        Primitive("main", "cylinder", (r, h / 2), (0.0, 0.0, h / 2)),
        _segment("handle_top", hr, (x_in, 0, z_top), (x_out, 0, z_top)),
        _segment("handle_grip", hr, (x_out, 0, z_top), (x_out, 0, z_bot)),
        _segment("handle_bottom", hr, (x_out, 0, z_bot), (x_in, 0, z_bot)),
    ]


def _sphere(g: Geometry) -> list[Primitive]:
    return [Primitive("main", "sphere", (g["radius"],), (0.0, 0.0, g["radius"]))]


def _ellipsoid(g: Geometry) -> list[Primitive]:
    return [Primitive("main", "ellipsoid", (g["rx"], g["ry"], g["rz"]), (0.0, 0.0, g["rz"]))]


def _capsule(g: Geometry) -> list[Primitive]:
    r = g["radius"]
    return [Primitive("main", "capsule", (r, g["length"] / 2 - r), (0.0, 0.0, r), _Q_Z_TO_X)]


def _tool(g: Geometry) -> list[Primitive]:
    """Handle (capsule along x, from x=0) and a head at its +x end; both rest on the floor."""
    hr, hl = g["handle_radius"], g["handle_length"]
    handle = Primitive("handle", "capsule", (hr, hl / 2 - hr), (hl / 2, 0.0, hr), _Q_Z_TO_X)
    hx, hy, hz = g["head_x"], g["head_y"], g["head_z"]
    if g["head"] == "shaft":  # thin cylinder on the handle axis (screwdriver)
        head = _segment("head", hy / 2, (hl - hr, 0, hr), (hl + hx, 0, hr), kind="cylinder")
    elif g["head"] == "box":  # overlaps the handle's end, like a hammer head or brush block
        head = Primitive("head", "box", (hx / 2, hy / 2, hz / 2), (hl - hr + hx / 2, 0.0, hz / 2))
    else:  # spoon bowl
        head = Primitive("head", "ellipsoid", (hx / 2, hy / 2, hz / 2), (hl - hr + hx / 2, 0.0, hz / 2))
    return [handle, head]


def _curved(g: Geometry) -> list[Primitive]:
    """Capsules along a circular arc in the xy plane (banana-like): chord `length`, sagitta `bend`."""
    r, chord, sag = g["radius"], g["length"], g["bend"]
    big_r = (chord**2 / 4 + sag**2) / (2 * sag)
    phi = math.asin(chord / (2 * big_r))
    th = np.linspace(-phi, phi, 5)
    pts = [(big_r * math.sin(t), big_r * math.cos(t) - big_r * math.cos(phi), r) for t in th]
    return [_segment(f"seg{i}", r, pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


def _dumbbell(g: Geometry) -> list[Primitive]:
    er, half = g["end_radius"], g["bar_length"] / 2
    return [
        Primitive("bar", "capsule", (g["bar_radius"], half), (0.0, 0.0, er), _Q_Z_TO_X),
        Primitive("end_a", "sphere", (er,), (-half, 0.0, er)),
        Primitive("end_b", "sphere", (er,), (half, 0.0, er)),
    ]


def _spool(g: Geometry) -> list[Primitive]:
    h, fh, fr = g["height"], g["flange_height"], g["flange_radius"]
    return [
        Primitive("flange_bottom", "cylinder", (fr, fh / 2), (0.0, 0.0, fh / 2)),
        Primitive("main", "cylinder", (g["radius"], h / 2 - fh), (0.0, 0.0, h / 2)),
        Primitive("flange_top", "cylinder", (fr, fh / 2), (0.0, 0.0, h - fh / 2)),
    ]


FAMILY_BUILDERS: dict[str, Callable[[Geometry], list[Primitive]]] = {
    "box": _box, "cylinder": _cylinder, "bottle": _bottle, "cup": _cup, "mug": _mug,
    "sphere": _sphere, "ellipsoid": _ellipsoid, "capsule": _capsule, "tool": _tool,
    "curved": _curved, "dumbbell": _dumbbell, "spool": _spool,
}  # fmt: skip


# ---------------------------------------------------------------- derived quantities


def primitives(family: str, geometry: Geometry | str) -> list[Primitive]:
    """The geoms of an object, centred on its bounding box (body frame). `geometry` may be JSON."""
    if family not in FAMILY_BUILDERS:
        raise UnknownNameError("object family", family, sorted(FAMILY_BUILDERS))
    g = json.loads(geometry) if isinstance(geometry, str) else geometry
    prims = FAMILY_BUILDERS[family](g)
    lo, hi = _bounds(prims)
    c = (lo + hi) / 2.0
    return [replace(p, pos=(p.pos[0] - c[0], p.pos[1] - c[1], p.pos[2] - c[2])) for p in prims]


def _bounds(prims: Sequence[Primitive]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.min([np.asarray(p.pos) - p.half_extent() for p in prims], axis=0)
    hi = np.max([np.asarray(p.pos) + p.half_extent() for p in prims], axis=0)
    return lo, hi


def extents(prims: Sequence[Primitive]) -> tuple[float, float, float]:
    """Full bounding-box extents (x, y, z) in metres."""
    lo, hi = _bounds(prims)
    return tuple(float(v) for v in hi - lo)  # type: ignore[return-value]


def total_volume(prims: Sequence[Primitive]) -> float:
    """Sum of the geoms' volumes in m^3 (small overlaps at joints are counted twice)."""
    return float(sum(p.volume for p in prims))


def rest_height(row: Row) -> float:
    """z of the body origin (m) when the object rests in its default pose on a plane at z = 0."""
    lo, _ = _bounds(primitives(row["family"], row["geometry"]))
    return float(-lo[2])


def grasp_width(row: Row) -> float:
    """The smallest horizontal bounding-box extent (m) in the default pose, for the grasp planner."""
    return float(min(row["size_x"], row["size_y"]))


def add_object(
    spec: mujoco.MjSpec,
    row: Row,
    *,
    name: str,
    pos: Sequence[float],
    quat: Sequence[float] = _Q_IDENTITY,
) -> mujoco.MjsBody:
    """Add the catalog object `row` to `spec.worldbody` as a free body named `name`.

    pos: (3,) metres, the body origin (bounding-box centre); quat: (4,) w-x-y-z. The free joint is
    `{name}_joint`, geoms are `{name}_{part}`. Body mass equals row["mass_kg"], shared by volume.
    """
    prims = primitives(row["family"], row["geometry"])
    vol = total_volume(prims)
    mass = float(row["mass_kg"])
    friction = [float(row["friction"]), OBJECT_CONTACT["friction_torsional"], OBJECT_CONTACT["friction_rolling"]]
    body = spec.worldbody.add_body(name=name, pos=list(pos), quat=list(quat))
    body.add_freejoint(name=f"{name}_joint")
    for p in prims:
        body.add_geom(
            name=f"{name}_{p.part}",
            type=getattr(mujoco.mjtGeom, f"mjGEOM_{p.type.upper()}"),
            size=list(p.size) + [0.0] * (3 - len(p.size)),
            pos=list(p.pos),
            quat=list(p.quat),
            mass=mass * p.volume / vol,
            rgba=[float(v) for v in row["rgba"]],
            friction=friction,
            condim=OBJECT_CONTACT["condim"],
            solref=list(OBJECT_CONTACT["solref"]),
            solimp=list(OBJECT_CONTACT["solimp"]) + [0.5, 2.0],
            priority=OBJECT_CONTACT["priority"],
        )
    return body

"""Mass properties of the primitives both simulators build from: mass, centre of mass, inertia tensor.

MuJoCo computes them from each geom when it compiles; PyBullet reads them from the URDF (with
URDF_USE_INERTIA_FROM_FILE), so they are computed here with MuJoCo's formulas from the same
primitives, and the two worlds carry the same inertias.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.sim.object_geometry import Primitive
from pipeline.sim.physics import matrix_from_quat


@dataclass(frozen=True)
class MassProperties:
    mass: float  # kg
    com: np.ndarray  # (3,) m, in the body frame
    inertia: np.ndarray  # (3, 3) kg m^2, about the centre of mass, body axes

    def with_rotor(self, axis: Sequence[float], armature: float) -> MassProperties:
        """Joint armature (a rotor inertia, kg m^2) about the unit `axis` added to the tensor, as a
        thin disc (half of it about the two other axes: a rigid body's moments obey the triangle
        inequality, and PyBullet zeroes a tensor that does not).

        PyBullet has no armature; as link inertia it also loads the parent joints a little (MuJoCo
        adds it to the joint's own diagonal only). It keeps the finger servos' explicit damping stable."""
        a = np.asarray(axis, dtype=float)
        a = a / np.linalg.norm(a)
        disc = np.outer(a, a) + 0.5 * (np.eye(3) - np.outer(a, a))
        return MassProperties(self.mass, self.com, self.inertia + armature * disc)


def primitive_inertia(p: Primitive, mass: float) -> np.ndarray:
    """(3, 3) inertia of one primitive about its own centre, in its own axes (MuJoCo's formulas)."""
    s = p.size
    if p.type == "box":
        a, b, c = s
        d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 3.0
    elif p.type == "cylinder":
        r, h = s
        side = mass * (3 * r * r + 4 * h * h) / 12.0
        d = np.array([side, side, mass * r * r / 2.0])
    elif p.type == "sphere":
        d = np.full(3, 0.4 * mass * s[0] ** 2)
    elif p.type == "ellipsoid":
        a, b, c = s
        d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 5.0
    elif p.type == "capsule":
        r, h = s
        v_cyl, v_sph = np.pi * r * r * 2 * h, 4.0 / 3.0 * np.pi * r**3
        mc, ms = mass * v_cyl / (v_cyl + v_sph), mass * v_sph / (v_cyl + v_sph)
        side = mc * (3 * r * r + 4 * h * h) / 12.0 + ms * (0.4 * r * r + h * h + 0.75 * h * r)
        d = np.array([side, side, mc * r * r / 2.0 + ms * 0.4 * r * r])
    else:
        raise ValueError(f"primitive {p.part!r}: unknown type {p.type!r}; known: box, cylinder, sphere, ellipsoid, capsule")
    return np.diag(d)


def combine(prims: Sequence[Primitive], masses: Sequence[float]) -> MassProperties:
    """Mass properties of a body made of `prims` with `masses` (kg each), about the body's COM."""
    if len(prims) != len(masses) or not prims:
        raise ValueError(f"combine needs one mass per primitive, got {len(prims)} primitives and {len(masses)} masses")
    total = float(sum(masses))
    pos = np.array([p.pos for p in prims], dtype=float)
    com = (np.asarray(masses)[:, None] * pos).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for p, m, x in zip(prims, masses, pos):
        R = matrix_from_quat(p.quat)
        d = x - com
        inertia += R @ primitive_inertia(p, m) @ R.T + m * (d @ d * np.eye(3) - np.outer(d, d))
    return MassProperties(total, com, inertia)


def by_volume(prims: Sequence[Primitive], mass: float) -> MassProperties:
    """A body of total `mass` shared among its primitives by volume (as object_geometry.add_object does)."""
    vol = sum(p.volume for p in prims)
    return combine(prims, [mass * p.volume / vol for p in prims])

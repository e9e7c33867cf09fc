"""URDF text for the PyBullet twin, generated from the same sources of truth as the MuJoCo world:
the hands from their HandSpec, the UR3e from its DH constants, the objects from their catalog rows.

Names follow the MuJoCo model (links = MuJoCo bodies, "hand/thumb_tip"; joints = MuJoCo joints), so
the env looks both worlds up the same way. A MuJoCo body with several hinges (the thumb's rotation and
flexion, the index's abduction and flexion) becomes a chain of links at one origin: a massless
"<body>/<joint>" frame per extra hinge, as MuJoCo composes the hinges of one body in order.
PyBullet has no ellipsoid: it is a unit-sphere mesh scaled to the semi-axes (a convex hull).
"""

from __future__ import annotations

import functools
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pipeline.crosssim.inertia import MassProperties, by_volume, combine
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import BASE_BODY, PREFIX
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.object_geometry import Primitive, Row, primitives
from pipeline.sim.physics import matrix_from_quat, quat_from_axis_angle

HAND_RGBA, TIP_RGBA, PALM_RGBA = (0.3, 0.3, 0.33, 1.0), (0.85, 0.75, 0.55, 1.0), (0.2, 0.2, 0.22, 1.0)
ARM_RGBA = (0.75, 0.77, 0.8, 1.0)
FRAME_MASS = 1e-4  # kg, and 1e-9 kg m^2: the hinge frames between two hinges of one MuJoCo body
SPHERE_MESH_SEGMENTS = (32, 16)  # slices, stacks of the unit sphere an ellipsoid is scaled from
# PyBullet pads a URDF's cylinders and meshes (convex hulls) by this collision margin (changeDynamics
# removes it from single-shape bodies only), so they are built that much smaller and their padded
# surfaces are the catalog's; boxes, spheres and capsules are exact
MARGIN_M = 0.001


def rpy(quat: Sequence[float]) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a MuJoCo (w, x, y, z) quaternion."""
    R = matrix_from_quat(quat)
    c = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], c)
    if c < 1e-9:  # gimbal lock: put the whole turn about z into yaw
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _n(x: float) -> str:
    return repr(float(x))


def _f(v: Sequence[float]) -> str:
    return " ".join(_n(x) for x in v)


def origin(pos: Sequence[float] = (0.0, 0.0, 0.0), quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_f(pos)}" rpy="{_f(rpy(quat))}"/>'


def quat_z_to(v: Sequence[float]) -> tuple[float, float, float, float]:
    """(w, x, y, z) rotation taking +z onto the direction `v` (as mju_quatZ2Vec)."""
    v = np.asarray(v, dtype=float) / np.linalg.norm(v)
    axis = np.cross((0.0, 0.0, 1.0), v)
    s, c = float(np.linalg.norm(axis)), float(v[2])
    if s < 1e-12:
        return (1.0, 0.0, 0.0, 0.0) if c > 0 else (0.0, 1.0, 0.0, 0.0)
    return tuple(quat_from_axis_angle(axis, math.atan2(s, c)))  # type: ignore[return-value]


@functools.cache
def sphere_mesh() -> str:
    """Path of a unit-sphere OBJ (written once per process into a temporary directory)."""
    slices, stacks = SPHERE_MESH_SEGMENTS
    lines = ["v 0 0 1", "v 0 0 -1"]
    for i in range(1, stacks):
        th = math.pi * i / stacks
        lines += [f"v {_n(math.sin(th) * math.cos(2 * math.pi * j / slices))} {_n(math.sin(th) * math.sin(2 * math.pi * j / slices))} {_n(math.cos(th))}" for j in range(slices)]
    ring = lambda i, j: 3 + (i - 1) * slices + j % slices  # noqa: E731  (1-based OBJ index)
    for j in range(slices):
        lines.append(f"f 1 {ring(1, j)} {ring(1, j + 1)}")
        lines.append(f"f 2 {ring(stacks - 1, j + 1)} {ring(stacks - 1, j)}")
        for i in range(1, stacks - 1):
            lines.append(f"f {ring(i, j)} {ring(i + 1, j)} {ring(i + 1, j + 1)} {ring(i, j + 1)}")
    path = Path(tempfile.mkdtemp(prefix="dexcopilot_crosssim_")) / "unit_sphere.obj"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def geometry(p: Primitive) -> str:
    s = p.size
    if p.type == "box":
        return f'<box size="{_f([2 * v for v in s])}"/>'
    if p.type == "cylinder":
        return f'<cylinder radius="{_n(s[0] - MARGIN_M)}" length="{_n(2 * (s[1] - MARGIN_M))}"/>'
    if p.type == "capsule":
        return f'<capsule radius="{_n(s[0])}" length="{_n(2 * s[1])}"/>'
    if p.type == "sphere":
        return f'<sphere radius="{_n(s[0])}"/>'
    if p.type == "ellipsoid":
        return f'<mesh filename="{sphere_mesh()}" scale="{_f([v - MARGIN_M for v in s])}"/>'
    raise ValueError(f"primitive {p.part!r}: no URDF geometry for type {p.type!r}")


def _material(rgba: Sequence[float]) -> str:
    return f'<material name="c{_f(rgba).replace(" ", "_")}"><color rgba="{_f(rgba)}"/></material>'


def link(name: str, mp: MassProperties | None, prims: Sequence[Primitive] = (), rgba: Sequence[float] = HAND_RGBA, collide: bool = True) -> str:
    """A <link> with its inertial (None: a massless frame) and a visual (+ collision) per primitive."""
    if mp is None:
        i = 1e-9
        inertial = f'<inertial><mass value="{FRAME_MASS}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    else:
        t = mp.inertia
        inertial = (
            f'<inertial>{origin(mp.com)}<mass value="{_n(mp.mass)}"/><inertia ixx="{_n(t[0, 0])}" iyy="{_n(t[1, 1])}" '
            f'izz="{_n(t[2, 2])}" ixy="{_n(t[0, 1])}" ixz="{_n(t[0, 2])}" iyz="{_n(t[1, 2])}"/></inertial>'
        )
    shapes = []
    for p in prims:
        o = origin(p.pos, p.quat)
        shapes.append(f"<visual>{o}<geometry>{geometry(p)}</geometry>{_material(rgba)}</visual>")
        if collide:
            shapes.append(f"<collision>{o}<geometry>{geometry(p)}</geometry></collision>")
    return f'<link name="{name}">{inertial}{"".join(shapes)}</link>'


def joint(name: str, parent: str, child: str, pos: Sequence[float], quat: Sequence[float], axis: Sequence[float] | None = None,
          limits: tuple[float, float] | None = None, effort: float = 0.0) -> str:  # fmt: skip
    """A revolute joint (with `axis`) or a fixed one (axis None) placing `child` in `parent`."""
    kind = "fixed" if axis is None else "revolute"
    body = f'<parent link="{parent}"/><child link="{child}"/>{origin(pos, quat)}'
    if axis is not None:
        lo, hi = limits if limits is not None else (-math.pi, math.pi)
        body += f'<axis xyz="{_f(axis)}"/><limit lower="{_n(lo)}" upper="{_n(hi)}" effort="{_n(effort)}" velocity="100"/>'
    return f'<joint name="{name}" type="{kind}">{body}</joint>'


def _robot(name: str, parts: Sequence[str]) -> str:
    # one element a line: PyBullet's URDF reader breaks lines longer than its buffer mid-word
    return f'<?xml version="1.0"?>\n<robot name="{name}">{"".join(parts)}</robot>\n'.replace("><", ">\n<")


def hand_parts(hand: HandSpec) -> list[str]:
    """Links and joints of the hand under its base link BASE_BODY (the wrist frame)."""
    torque = {a.joint: a.max_torque for a in hand.actuators}
    palm = Primitive("palm", "box", hand.palm_half_size, hand.palm_pos)
    parts = [link(BASE_BODY, combine([palm], [hand.palm_mass]), [palm], PALM_RGBA)]
    for finger in hand.fingers:
        parent = BASE_BODY
        for i, seg in enumerate(finger.segments):
            last = i == len(finger.segments) - 1
            body = f"{PREFIX}{finger.name}_tip" if last else f"{PREFIX}{finger.name}_link{i}"
            pos, quat = (finger.base_pos, finger.base_quat) if i == 0 else ((0.0, 0.0, finger.segments[i - 1].length), (1.0, 0.0, 0.0, 0.0))
            capsule = Primitive(f"seg{i}", "capsule", (seg.radius, seg.length / 2), (0.0, 0.0, seg.length / 2))
            for k, js in enumerate(seg.joints):
                final = k == len(seg.joints) - 1
                child = body if final else f"{body}/{js.name}"
                if final:
                    mp = combine([capsule], [hand.segment_mass]).with_rotor(js.axis, hand.joint_armature)
                    parts.append(link(child, mp, [capsule], TIP_RGBA if last else HAND_RGBA))
                else:  # a hinge frame: it carries this hinge's rotor, the segment carries the last one's
                    frame = MassProperties(FRAME_MASS, np.zeros(3), np.eye(3) * 1e-9).with_rotor(js.axis, hand.joint_armature)
                    parts.append(link(child, frame))
                parts.append(joint(PREFIX + js.name, parent, child, pos, quat, js.axis, js.range, torque.get(js.name, 0.0)))
                parent, pos, quat = child, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    return parts


def hand_urdf(hand: HandSpec) -> str:
    """The hand alone (handheld mode: a free base the operator's weld moves)."""
    return _robot(f"hand_{hand.name}", hand_parts(hand))


def arm_urdf(hand: HandSpec, flange_to_hand_quat: Sequence[float]) -> str:
    """The UR3e from its DH constants (link i+1 at (a_i, 0, d_i), turned by Rx(alpha_i)) with the
    hand on its flange. Base and link 1 sit on the mount and never collide (as in MuJoCo)."""
    base_cyl = Primitive("base", "cylinder", (0.064, 0.045), (0.0, 0.0, 0.045))
    parts = [link(UR.BASE_BODY, combine([base_cyl], [2.0]), [base_cyl], ARM_RGBA, collide=False)]
    parent = UR.BASE_BODY
    for i in range(6):
        end = np.array([UR.DH_A[i], 0.0, UR.DH_D[i]])
        r, m = UR.LINK_RADIUS[i], UR.LINK_MASS[i]
        housing = Primitive(f"housing{i + 1}", "cylinder", (r, r * 0.9), (0.0, 0.0, 0.0))
        prims, masses = [housing], [m]
        if np.linalg.norm(end) > 1e-6:
            prims.append(Primitive(f"link{i + 1}", "capsule", (r * 0.8, float(np.linalg.norm(end)) / 2), tuple(end / 2), quat_z_to(end)))
            masses = [m * 0.4, m * 0.6]
        mp = combine(prims, masses).with_rotor((0.0, 0.0, 1.0), UR.JOINT_ARMATURE)
        parts.append(link(UR.LINK_BODIES[i], mp, prims, ARM_RGBA, collide=i > 0))
        pos = (0.0, 0.0, 0.0) if i == 0 else (UR.DH_A[i - 1], 0.0, UR.DH_D[i - 1])
        quat = (1.0, 0.0, 0.0, 0.0) if i == 0 else quat_from_axis_angle((1, 0, 0), UR.DH_ALPHA[i - 1])
        limit = (-UR.JOINT_LIMIT, UR.JOINT_LIMIT)
        parts.append(joint(UR.JOINT_NAMES[i], parent, UR.LINK_BODIES[i], pos, quat, (0, 0, 1), limit, UR.JOINT_TORQUE_LIMIT[i]))
        parent = UR.LINK_BODIES[i]
    parts.append(link(UR.FLANGE_SITE, None))
    parts.append(joint(UR.FLANGE_SITE + "_mount", parent, UR.FLANGE_SITE, (0.0, 0.0, UR.DH_D[5]), (1.0, 0.0, 0.0, 0.0)))
    parts += hand_parts(hand)
    parts.append(joint(PREFIX + "mount", UR.FLANGE_SITE, BASE_BODY, (0.0, 0.0, 0.0), flange_to_hand_quat))
    return _robot(f"ur3e_{hand.name}", parts)


def object_mass_properties(row: Row) -> MassProperties:
    return by_volume(primitives(row["family"], row["geometry"]), float(row["mass_kg"]))


def object_urdf(row: Row) -> str:
    """A catalog object as one link (origin = its bounding-box centre, as the MuJoCo body)."""
    prims = primitives(row["family"], row["geometry"])
    rgba = [float(v) for v in row["rgba"]]
    return _robot("object", [link("object", object_mass_properties(row), prims, rgba)])

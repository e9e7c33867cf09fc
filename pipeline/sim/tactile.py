"""Tri-axial fingertip tactile arrays: a 10 x 12 taxel grid per fingertip, forces in newtons.

MuJoCo contacts are points and nearly rigid, so each contact's solver force (mj_contactForce) is
spread over the taxels of the elastomer pad around the contact point with a Gaussian whose radius
grows with the normal force as in Hertzian contact (a ~ F^(1/3)). Forces are those the fingertip
applies to what it touches (so a pressing contact has a positive normal component). Each taxel
reports the part it carries in its own frame [normal, shear_1 (proximal->distal), shear_2]; rotated back
into the fingertip frame the taxels of a tip sum exactly to that tip's resultant. Contacts on the
back of a fingertip, outside the pad, are not sensed (as on the real sensor). Slip is the
force-weighted tangential sliding speed between fingertip and the touched body at the contacts.

The native `<tactile>` sensor reports penetration depth only and fires only with taxels outside the
collision surface (../shared/reference/mujoco-sim-facts.md), so it is not used here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.sim.hand import names as hand_names
from pipeline.sim.hands.spec import HandSpec, TactilePadSpec

PATCH_RADIUS_AT_1N = 0.002  # m, Gaussian sigma of the contact patch at 1 N normal force
PATCH_RADIUS_RANGE = (0.0012, 0.005)  # m
KERNEL_CUTOFF = 3.0  # sigmas; taxels beyond read exactly zero


@dataclass(frozen=True)
class PadGeometry:
    """Taxel layout of one fingertip pad, in the fingertip body frame."""

    pos: np.ndarray  # (R, C, 3) m
    frames: np.ndarray  # (R, C, 3, 3) rows [normal, t1, t2]
    s: np.ndarray  # (R,) arc length along the pad, m
    phi: np.ndarray  # (C,) angle across the pad, rad (0 = palmar)
    length: float  # cylinder length of the tip capsule, m
    radius: float  # m
    s_bounds: tuple[float, float]
    phi_bound: float


def pad_geometry(length: float, radius: float, pad: TactilePadSpec) -> PadGeometry:
    s = np.linspace(pad.start, length + radius * pad.dome_angle, pad.rows)
    phi = np.linspace(-pad.arc / 2, pad.arc / 2, pad.cols)
    beta = np.clip((s - length) / radius, 0.0, None)[:, None]  # elevation on the dome
    z = np.where(s[:, None] <= length, s[:, None], length + radius * np.sin(beta))
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    cb, sb = np.cos(beta), np.sin(beta)
    normal = np.stack(np.broadcast_arrays(cb * sp, cb * cp, sb), axis=-1)
    pos = radius * normal.copy()
    pos[..., 2] = z
    t1 = np.stack(np.broadcast_arrays(-sb * sp, -sb * cp, cb), axis=-1)
    t2 = np.cross(normal, t1)
    ds = (s[-1] - s[0]) / (pad.rows - 1) / 2
    dphi = pad.arc / (pad.cols - 1) / 2
    return PadGeometry(
        pos=pos,
        frames=np.stack([normal, t1, t2], axis=-2),
        s=s,
        phi=phi,
        length=length,
        radius=radius,
        s_bounds=(float(s[0] - ds), float(s[-1] + ds)),
        phi_bound=float(pad.arc / 2 + dphi),
    )


@dataclass
class TactileReading:
    raw: np.ndarray  # (n_tips, R, C, 3) float32 N, [normal, shear_1, shear_2] in each taxel frame
    force: np.ndarray  # (n_tips, 3) float32 N, resultant of each tip's contacts, fingertip frame
    slip: np.ndarray  # (n_tips,) float32 m/s


class TactileSensor:
    """Reads every fingertip pad of a built hand from MjData."""

    def __init__(self, model: mujoco.MjModel, hand: HandSpec) -> None:
        self.model = model
        hn = hand_names(hand)
        self.tip_bodies = np.array([model.body(b).id for b in hn.tip_bodies])
        tip_geoms = [model.geom(g).id for g in hn.tip_geoms]
        self.pads = [
            pad_geometry(f.segments[-1].length, f.segments[-1].radius, hand.pad) for f in hand.fingers
        ]
        self.shape = (len(tip_geoms), hand.pad.rows, hand.pad.cols, 3)
        tip_of_geom = [-1] * model.ngeom
        for i, g in enumerate(tip_geoms):
            tip_of_geom[g] = i
        # plain Python lists: the per-contact code reads them as floats
        self._tip_of_geom_list = tip_of_geom
        self._tip_body_list = [int(b) for b in self.tip_bodies]
        self._geom_body_list = model.geom_bodyid.tolist()
        self._pad_bounds = [pad_bounds(p) for p in self.pads]
        self._f6 = np.zeros(6)
        self._v6 = np.zeros(6)

    def read(self, data: mujoco.MjData, raw: bool = True) -> TactileReading:
        """All fingertips. Per-contact geometry runs on Python floats: with the handful of contacts
        a grasp has, that is several times faster than small numpy arrays."""
        n_tips = self.shape[0]
        force = [[0.0, 0.0, 0.0] for _ in range(n_tips)]
        slip_num, slip_den = [0.0] * n_tips, [0.0] * n_tips
        patches: list[list[tuple[float, float, float, tuple[float, float, float]]]] = [[] for _ in range(n_tips)]
        n = data.ncon
        if n:
            con = data.contact
            geoms = con.geom[:n].tolist()
            tip_of = self._tip_of_geom_list
            velocities: dict[int, list[float]] = {}
            for i, (g1, g2) in enumerate(geoms):
                t1, t2 = tip_of[g1], tip_of[g2]
                if (t1 < 0 and t2 < 0) or con.efc_address[i] < 0:
                    continue
                mujoco.mj_contactForce(self.model, data, i, self._f6)
                fr = con.frame[i].tolist()
                fc = self._f6[:3].tolist()
                # world force on geom2: frame^T f
                fw = [fr[0] * fc[0] + fr[3] * fc[1] + fr[6] * fc[2],
                      fr[1] * fc[0] + fr[4] * fc[1] + fr[7] * fc[2],
                      fr[2] * fc[0] + fr[5] * fc[1] + fr[8] * fc[2]]  # fmt: skip
                pos = con.pos[i].tolist()
                for tip, sign, own, other in ((t1, 1.0, g1, g2), (t2, -1.0, g2, g1)):
                    if tip < 0:
                        continue
                    # sign: the fingertip pushes the other body with +f_on_geom2 when it is geom1
                    self._add_side(data, tip, sign, own, other, pos, fw, fr, force, slip_num, slip_den, patches[tip], velocities)
        out_raw = np.zeros(self.shape, dtype=np.float32)
        if raw:
            for tip, contacts in enumerate(patches):
                if contacts:
                    out_raw[tip] = self._taxel_map(tip, contacts)
        slip = [a / b if b > 0 else 0.0 for a, b in zip(slip_num, slip_den)]
        return TactileReading(out_raw, np.array(force, dtype=np.float32), np.array(slip, dtype=np.float32))

    def _add_side(self, data, tip, sign, own, other, pos, fw, fr, force, slip_num, slip_den, patches, velocities) -> None:
        body = self._tip_body_list[tip]
        hit = pad_contact(self._pad_bounds[tip], data.xmat[body].tolist(), data.xpos[body].tolist(), pos, fw, sign)
        if hit is None:
            return  # off the pad: the sensor does not feel it
        s, phi, fn, f = hit
        acc = force[tip]
        acc[0] += f[0]
        acc[1] += f[1]
        acc[2] += f[2]
        patches.append(hit)
        rel = self._point_velocity(data, own, pos, velocities)
        rel_o = self._point_velocity(data, other, pos, velocities)
        slip_num[tip] += fn * tangential_speed(rel, rel_o, fr)
        slip_den[tip] += fn

    def _point_velocity(self, data, geom: int, pos, velocities: dict[int, list[float]]) -> tuple[float, float, float]:
        body = self._geom_body_list[geom]
        v = velocities.get(body)
        if v is None:
            mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY, body, self._v6, 0)
            v = velocities[body] = self._v6.tolist()
        x = data.xpos[body].tolist()
        r = (pos[0] - x[0], pos[1] - x[1], pos[2] - x[2])
        return (v[3] + v[1] * r[2] - v[2] * r[1], v[4] + v[2] * r[0] - v[0] * r[2], v[5] + v[0] * r[1] - v[1] * r[0])

    def _taxel_map(self, tip: int, contacts: list) -> np.ndarray:
        return taxel_map(self.pads[tip], contacts)


# ---------------------------------------------------------------- the patch model (simulator-free)
# Contacts reach it as Python floats in the world frame, from MuJoCo (above) or PyBullet
# (pipeline/crosssim/tactile.py): both simulators' fingertips feel through the same pad.

PadBounds = tuple[float, float, float, float, float]  # length, radius, s_lo, s_hi, phi_bound


def pad_bounds(pad: PadGeometry) -> PadBounds:
    return (pad.length, pad.radius, pad.s_bounds[0], pad.s_bounds[1], pad.phi_bound)


def pad_contact(bounds: PadBounds, R: list[float], x: list[float], pos: list[float], fw: list[float], sign: float) -> tuple[float, float, float, tuple[float, float, float]] | None:
    """Where a contact lands on a fingertip pad: (s, phi, normal force, force in the tip frame), or None
    off the pad. R (9,) row-major / x (3,): the tip body's world rotation and position; pos (3,) the
    contact point, m; fw (3,) the world contact force, N, which `sign` turns into the force the tip applies."""
    d = (pos[0] - x[0], pos[1] - x[1], pos[2] - x[2])
    # local = R^T v
    p = (R[0] * d[0] + R[3] * d[1] + R[6] * d[2], R[1] * d[0] + R[4] * d[1] + R[7] * d[2], R[2] * d[0] + R[5] * d[1] + R[8] * d[2])
    f = (sign * (R[0] * fw[0] + R[3] * fw[1] + R[6] * fw[2]),
         sign * (R[1] * fw[0] + R[4] * fw[1] + R[7] * fw[2]),
         sign * (R[2] * fw[0] + R[5] * fw[1] + R[8] * fw[2]))  # fmt: skip
    length, radius, s_lo, s_hi, phi_bound = bounds
    if p[2] > length:
        vz = p[2] - length
        s = length + radius * math.atan2(vz, math.hypot(p[0], p[1]))
        c = (0.0, 0.0, length)
    else:
        s = p[2]
        c = (0.0, 0.0, max(p[2], 0.0))
    phi = math.atan2(p[0], p[1])
    if not (s_lo <= s <= s_hi) or abs(phi) > phi_bound:
        return None
    nx, ny, nz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    norm = math.sqrt(nx * nx + ny * ny + nz * nz) + 1e-12
    fn = max((f[0] * nx + f[1] * ny + f[2] * nz) / norm, 0.0)
    return s, phi, fn, f


def tangential_speed(v: tuple[float, float, float], v_other: tuple[float, float, float], normal: list[float]) -> float:
    """|tangential part of v - v_other| against the contact `normal` (its first 3 entries, unit), m/s."""
    rx, ry, rz = v[0] - v_other[0], v[1] - v_other[1], v[2] - v_other[2]
    vn = rx * normal[0] + ry * normal[1] + rz * normal[2]
    tx, ty, tz = rx - vn * normal[0], ry - vn * normal[1], rz - vn * normal[2]
    return math.sqrt(tx * tx + ty * ty + tz * tz)


def taxel_map(pad: PadGeometry, contacts: list) -> np.ndarray:
    """(R, C, 3) [normal, shear_1, shear_2] per taxel from the contacts (s, phi, fn, f) on one pad."""
    vectors = np.zeros(pad.pos.shape)
    for s, phi, fn, f in contacts:
        vectors += _patch_weights(pad, s, phi, fn)[..., None] * np.asarray(f)
    return np.einsum("rcij,rcj->rci", pad.frames, vectors)


def _patch_weights(pad: PadGeometry, s: float, phi: float, fn: float) -> np.ndarray:
    """(R, C) weights summing to 1: the contact patch around (s, phi)."""
    sigma = min(max(PATCH_RADIUS_AT_1N * math.cbrt(max(fn, 1e-6)), PATCH_RADIUS_RANGE[0]), PATCH_RADIUS_RANGE[1])
    ds2 = ((pad.s - s) / sigma) ** 2
    dw2 = ((pad.radius / sigma) * (pad.phi - phi)) ** 2
    d2 = ds2[:, None] + dw2[None, :]
    w = np.exp(-0.5 * d2)
    w[d2 > KERNEL_CUTOFF**2] = 0.0
    total = w.sum()
    if total <= 0:  # a very small patch between taxels: give it to the nearest taxel
        w = np.zeros_like(d2)
        w.flat[np.argmin(d2)] = 1.0
        return w
    return w / total


def taxel_sum_in_tip_frame(pad: PadGeometry, raw_tip: np.ndarray) -> np.ndarray:
    """(3,) taxel forces of one pad summed after rotating each into the fingertip frame."""
    return np.einsum("rcij,rci->j", pad.frames, raw_tip.astype(float))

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
        self.geom_to_tip = {g: i for i, g in enumerate(tip_geoms)}
        self._tip_geom_array = np.array(tip_geoms)
        self.pads = [
            pad_geometry(f.segments[-1].length, f.segments[-1].radius, hand.pad) for f in hand.fingers
        ]
        self.shape = (len(tip_geoms), hand.pad.rows, hand.pad.cols, 3)
        self._f6 = np.zeros(6)
        self._v1, self._v2 = np.zeros(6), np.zeros(6)

    def read(self, data: mujoco.MjData, raw: bool = True) -> TactileReading:
        out_raw = np.zeros(self.shape, dtype=np.float32)
        force = np.zeros((self.shape[0], 3))
        slip_num = np.zeros(self.shape[0])
        slip_den = np.zeros(self.shape[0])
        n = data.ncon
        if n:
            geoms = data.contact.geom[:n]
            hits = np.nonzero(np.isin(geoms, self._tip_geom_array).any(axis=1))[0]
            for i in hits:
                self._add_contact(data, int(i), out_raw, force, slip_num, slip_den, raw)
        slip = np.divide(slip_num, slip_den, out=np.zeros_like(slip_num), where=slip_den > 0)
        return TactileReading(out_raw, force.astype(np.float32), slip.astype(np.float32))

    def _add_contact(self, data, i, out_raw, force, slip_num, slip_den, raw) -> None:
        c = data.contact[i]
        if c.efc_address < 0:
            return
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        mujoco.mj_contactForce(self.model, data, i, self._f6)
        frame = c.frame.reshape(3, 3)
        f_world = frame.T @ self._f6[:3]  # on geom2
        for geom, sign, other in ((g1, -1.0, g2), (g2, 1.0, g1)):
            tip = self.geom_to_tip.get(geom)
            if tip is None:
                continue
            body = self.tip_bodies[tip]
            R = data.xmat[body].reshape(3, 3)
            p_local = R.T @ (c.pos - data.xpos[body])
            f_local = -R.T @ (sign * f_world)  # force the fingertip applies to the other body
            pad = self.pads[tip]
            where = _pad_coords(pad, p_local)
            if where is None:
                continue
            force[tip] += f_local
            fn = max(float(f_local @ _surface_normal(pad, p_local)), 0.0)
            if raw:
                w = _patch_weights(pad, *where, fn)
                out_raw[tip] += (w[..., None] * np.einsum("rcij,j->rci", pad.frames, f_local)).astype(np.float32)
            speed = self._sliding_speed(data, c, geom, other, frame[0])
            slip_num[tip] += fn * speed
            slip_den[tip] += fn

    def _sliding_speed(self, data, c, geom, other, normal) -> float:
        m = self.model
        v = []
        for g, buf in ((geom, self._v1), (other, self._v2)):
            b = m.geom_bodyid[g]
            mujoco.mj_objectVelocity(m, data, mujoco.mjtObj.mjOBJ_BODY, b, buf, 0)
            v.append(buf[3:] + np.cross(buf[:3], c.pos - data.xpos[b]))
        rel = v[0] - v[1]
        rel_t = rel - (rel @ normal) * normal
        return float(np.linalg.norm(rel_t))


def _surface_normal(pad: PadGeometry, p: np.ndarray) -> np.ndarray:
    centre = np.array([0.0, 0.0, min(max(p[2], 0.0), pad.length)])
    n = p - centre
    return n / (np.linalg.norm(n) + 1e-12)


def _pad_coords(pad: PadGeometry, p: np.ndarray) -> tuple[float, float] | None:
    """(s, phi) of a point on the tip capsule, or None when it is off the pad."""
    if p[2] <= pad.length:
        s, phi = float(p[2]), float(np.arctan2(p[0], p[1]))
    else:
        v = p - np.array([0.0, 0.0, pad.length])
        rho = float(np.hypot(v[0], v[1]))
        s = pad.length + pad.radius * float(np.arctan2(v[2], rho))
        phi = float(np.arctan2(v[0], v[1]))
    if not (pad.s_bounds[0] <= s <= pad.s_bounds[1]) or abs(phi) > pad.phi_bound:
        return None
    return s, phi


def _patch_weights(pad: PadGeometry, s: float, phi: float, fn: float) -> np.ndarray:
    """(R, C) weights summing to 1: the contact patch around (s, phi)."""
    sigma = float(np.clip(PATCH_RADIUS_AT_1N * np.cbrt(max(fn, 1e-6)), *PATCH_RADIUS_RANGE))
    ds = (pad.s - s)[:, None]
    dw = (pad.radius * (pad.phi - phi))[None, :]
    d2 = (ds**2 + dw**2) / sigma**2
    w = np.where(d2 <= KERNEL_CUTOFF**2, np.exp(-0.5 * d2), 0.0)
    total = w.sum()
    if total <= 0:  # a very small patch between taxels: give it to the nearest taxel
        w = np.zeros_like(d2)
        w[np.unravel_index(np.argmin(d2), d2.shape)] = 1.0
        return w
    return w / total


def taxel_sum_in_tip_frame(pad: PadGeometry, raw_tip: np.ndarray) -> np.ndarray:
    """(3,) taxel forces of one pad summed after rotating each into the fingertip frame."""
    return np.einsum("rcij,rci->j", pad.frames, raw_tip.astype(float))

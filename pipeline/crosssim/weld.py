"""MuJoCo's handheld weld as a spring: its stiffness along each hand axis, measured on MuJoCo's model.

MuJoCo's soft weld (solref 0.005, solimp 0.95-0.99, pipeline/sim/world.py) yields in proportion to
the effective mass its constraint rows see, so it is soft across the palm and along the fingers
(about 1 kN/m on xhand) and stiff along the palm normal. The PyBullet twin's weld (actuation.SoftWeld)
uses the same stiffness, measured here once per hand: a force (torque) on the free hand base along
one hand axis, the offset it settles at.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from pipeline.sim.hand import BASE_BODY
from pipeline.sim.physics import quat_mul
from pipeline.sim.world import WorldLayout, build_spec

PROBE_FORCE_N, PROBE_TORQUE_NM = 20.0, 0.5
PROBE_STEPS = 960  # 2 s at 480 Hz: the offset has settled
WELD_DAMPING_RATIO = 0.15  # MuJoCo's weld overshoots a force step by ~60 %: lightly damped
IDENTITY_POSE = (0.05, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0)  # hand axes = world axes


@functools.cache
def weld_solver(hand: str) -> tuple[np.ndarray, np.ndarray]:
    """(solref (2,), solimp (5,)) of MuJoCo's handheld weld, read from the compiled model."""
    m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=IDENTITY_POSE), 1 / 480).compile()
    weld = int(np.flatnonzero(m.eq_type == mujoco.mjtEq.mjEQ_WELD)[0])
    return m.eq_solref[weld].copy(), m.eq_solimp[weld].copy()


def impedance(r: np.ndarray, solimp: tuple[float, ...]) -> np.ndarray:
    """MuJoCo's constraint impedance d(r) per row: dmin at r = 0 to dmax at |r| >= width, along a
    power sigmoid with its midpoint at `mid` (solimp = dmin, dmax, width, mid, power, as floats)."""
    dmin, dmax, width, mid, power = solimp
    x = np.clip(np.abs(r) / width, 0.0, 1.0)
    y = np.where(x <= mid, x**power / mid ** (power - 1), 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1))
    return dmin + y * (dmax - dmin)


class WeldReference:
    """Where MuJoCo's soft weld drives the hand when nothing pushes on it: each row's reference
    acceleration a = -b v - k d(r) r (b = 2 / (dmax timeconst), k = 1 / (dmax timeconst dampratio)^2,
    r the row's offset from the target), integrated implicitly. On the weld's stiff rows MuJoCo's hand
    follows this reference (its regulariser is small beside the hand's inverse inertia), so a target
    that jumps at the control rate is approached critically damped over ~5-10 ms; a spring as stiff
    as MuJoCo's static stiffness would jump in one physics step and ring (docs/crosssim.md, the weld's
    tracking). Position rows in world axes; rotation as a rotation vector.
    """

    def __init__(self, hand: str, target: np.ndarray, dt: float) -> None:
        (timeconst, dampratio), solimp = weld_solver(hand)
        self.solimp = tuple(float(v) for v in solimp)  # parsed once: impedance() runs twice per physics step
        dmax = self.solimp[1]
        self.b, self.k, self.dt = 2.0 / (dmax * timeconst), 1.0 / (dmax * timeconst * dampratio) ** 2, dt
        self.pos, self.quat = np.array(target[:3], dtype=float), np.array(target[3:], dtype=float)
        self.vel, self.omega = np.zeros(3), np.zeros(3)

    def step(self, target: np.ndarray) -> None:
        """Advance one physics step towards `target` (7,: position, quaternion w-x-y-z)."""
        self.vel = self._advance(self.vel, np.asarray(target[:3], dtype=float) - self.pos)
        self.pos = self.pos + self.dt * self.vel
        self.omega = self._advance(self.omega, rotation_vector(quat_mul(np.asarray(target[3:], dtype=float), quat_conj(self.quat))))
        self.quat = quat_mul(quat_from_rotation_vector(self.dt * self.omega), self.quat)
        self.quat /= norm(self.quat)

    def _advance(self, v: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Backward Euler of a = -b v + k d (error) error, error = target - current."""
        kd = self.k * impedance(error, self.solimp)
        return (v + self.dt * kd * error) / (1.0 + self.dt * self.b + self.dt**2 * kd)


_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * _CONJ


def norm(v: np.ndarray) -> float:
    """np.linalg.norm of a 1-D float vector, computed as it does (sqrt of v.dot(v)) without its overhead."""
    return math.sqrt(v.dot(v))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of two 3-vectors, with its products and differences (no fused multiply-add in either)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """The rotation vector (axis x angle, rad) of a unit quaternion w-x-y-z, the short way round."""
    q = -q if q[0] < 0 else q
    n = norm(q[1:])
    return q[1:] / n * 2.0 * np.arctan2(n, q[0]) if n > 1e-12 else np.zeros(3)


def quat_from_rotation_vector(v: np.ndarray) -> np.ndarray:
    angle = norm(v)
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * v / angle])


@functools.cache
def weld_stiffness(hand: str) -> tuple[np.ndarray, np.ndarray]:
    """((3,) N/m, (3,) N m/rad): MuJoCo's weld stiffness along the hand's x, y, z axes."""
    m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=IDENTITY_POSE), 1 / 480).compile()
    d = mujoco.MjData(m)
    b = m.body(BASE_BODY).id
    lin, rot = np.zeros(3), np.zeros(3)
    for axis in range(3):
        for out, slot, load in ((lin, axis, PROBE_FORCE_N), (rot, 3 + axis, PROBE_TORQUE_NM)):
            mujoco.mj_resetData(m, d)
            d.xfrc_applied[b, slot] = load
            for _ in range(PROBE_STEPS):
                mujoco.mj_step(m, d)
            if slot < 3:
                offset = float(d.xpos[b][axis] - IDENTITY_POSE[axis])
            else:
                turn = np.zeros(3)
                mujoco.mju_subQuat(turn, d.xquat[b], np.array(IDENTITY_POSE[3:]))
                offset = float(turn[axis])
            out[axis] = load / offset
    return lin, rot

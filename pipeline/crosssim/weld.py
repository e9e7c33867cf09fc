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


Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w-x-y-z


def impedance(r: float, solimp: tuple[float, ...]) -> float:
    """MuJoCo's constraint impedance d(r) of one row: dmin at r = 0 to dmax at |r| >= width, along a
    power sigmoid with its midpoint at `mid` (solimp = dmin, dmax, width, mid, power, as floats)."""
    dmin, dmax, width, mid, power = solimp
    x = min(abs(r) / width, 1.0)
    y = x**power / mid ** (power - 1) if x <= mid else 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1)
    return dmin + y * (dmax - dmin)


class WeldReference:
    """Where MuJoCo's soft weld drives the hand when nothing pushes on it: each row's reference
    acceleration a = -b v - k d(r) r (b = 2 / (dmax timeconst), k = 1 / (dmax timeconst dampratio)^2,
    r the row's offset from the target), integrated implicitly. On the weld's stiff rows MuJoCo's hand
    follows this reference (its regulariser is small beside the hand's inverse inertia), so a target
    that jumps at the control rate is approached critically damped over ~5-10 ms; a spring as stiff
    as MuJoCo's static stiffness would jump in one physics step and ring (docs/crosssim.md, the weld's
    tracking). Position rows in world axes; rotation as a rotation vector.

    It steps every physics step (480 Hz), so its state is plain Python floats (`pos`, `vel`, `omega`
    3-tuples, `quat` w-x-y-z): on 3- and 4-vectors they run several times faster than numpy arrays.
    """

    def __init__(self, hand: str, target: np.ndarray, dt: float) -> None:
        (timeconst, dampratio), solimp = weld_solver(hand)
        self.solimp = tuple(float(v) for v in solimp)
        dmax = self.solimp[1]
        self.b, self.k, self.dt = 2.0 / (dmax * timeconst), 1.0 / (dmax * timeconst * dampratio) ** 2, float(dt)
        self._den0, self._dt2 = 1.0 + self.dt * self.b, self.dt**2  # backward Euler's denominator: den0 + dt^2 kd
        t = [float(v) for v in target]
        self.pos: Vec3 = (t[0], t[1], t[2])
        self.quat: Quat = (t[3], t[4], t[5], t[6])
        self.vel: Vec3 = (0.0, 0.0, 0.0)
        self.omega: Vec3 = (0.0, 0.0, 0.0)

    def step(self, target: tuple[float, ...]) -> None:
        """Advance one physics step towards `target` (7 floats: position, quaternion w-x-y-z)."""
        p, dt = self.pos, self.dt
        v = self.vel = self._advance(self.vel, (target[0] - p[0], target[1] - p[1], target[2] - p[2]))
        self.pos = (p[0] + dt * v[0], p[1] + dt * v[1], p[2] + dt * v[2])
        w = self.omega = self._advance(self.omega, rotation_vector(quat_mul(target[3:], quat_conj(self.quat))))
        q = quat_mul(quat_from_rotation_vector((dt * w[0], dt * w[1], dt * w[2])), self.quat)
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        self.quat = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)

    def _advance(self, v: Vec3, error: Vec3) -> Vec3:
        """Backward Euler of a = -b v + k d (error) error per row, error = target - current."""
        k, dt, solimp = self.k, self.dt, self.solimp
        out = []
        for vi, ei in zip(v, error):
            kd = k * impedance(ei, solimp)
            out.append((vi + dt * kd * ei) / (self._den0 + self._dt2 * kd))
        return (out[0], out[1], out[2])


def quat_conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def quat_mul(a: Quat, b: Quat) -> Quat:
    """a * b (w-x-y-z), MuJoCo's mju_mulQuat on floats."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)  # fmt: skip


def rotation_matrix(q: Quat) -> tuple[float, ...]:
    """The row-major 3 x 3 rotation (9 floats) of a unit quaternion w-x-y-z, MuJoCo's mju_quat2Mat."""
    w, x, y, z = q
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    wx, wy, wz, xy, xz, yz = w * x, w * y, w * z, x * y, x * z, y * z
    return (ww + xx - yy - zz, 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), ww - xx + yy - zz, 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), ww - xx - yy + zz)  # fmt: skip


def rotate(R: tuple[float, ...], v: Vec3) -> Vec3:
    """R v for a row-major 3 x 3 R."""
    return (R[0] * v[0] + R[1] * v[1] + R[2] * v[2], R[3] * v[0] + R[4] * v[1] + R[5] * v[2], R[6] * v[0] + R[7] * v[1] + R[8] * v[2])


def rotate_back(R: tuple[float, ...], v: Vec3) -> Vec3:
    """R^T v for a row-major 3 x 3 R."""
    return (R[0] * v[0] + R[3] * v[1] + R[6] * v[2], R[1] * v[0] + R[4] * v[1] + R[7] * v[2], R[2] * v[0] + R[5] * v[1] + R[8] * v[2])


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotation_vector(q: Quat) -> Vec3:
    """The rotation vector (axis x angle, rad) of a unit quaternion w-x-y-z, the short way round."""
    w, x, y, z = q
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n <= 1e-12:
        return (0.0, 0.0, 0.0)
    s = 2.0 * math.atan2(n, w) / n
    return (x * s, y * s, z * s)


def quat_from_rotation_vector(v: Vec3) -> Quat:
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if angle < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    s = math.sin(angle / 2) / angle
    return (math.cos(angle / 2), v[0] * s, v[1] * s, v[2] * s)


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

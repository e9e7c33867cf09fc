"""Physics settings shared by every model: solver options, contact parameters, collision groups."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

# Elliptic cones + impratio 10 + friction >= 0.5 are what make MuJoCo grasps hold
# (../shared/reference/mujoco-sim-facts.md, "Grasp physics that held").
# ls_iterations: MuJoCo's default 50. Capped at 20, the Newton solver's line search ran out in tight
# contact configurations (a 20 g dice squeezed between thumb and ring finger, the thumb's capsule on a
# mug's cylinder, a finger slamming into a bottle) and stopped before it found a good step: the
# accelerations diverged within a few steps ("bad qacc", MuJoCo reset the state). With 50, 758
# episodes of every kind the DAG runs went without one warning (docs/reliability.md).
SOLVER_OPTIONS = dict(
    integrator=mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    cone=mujoco.mjtCone.mjCONE_ELLIPTIC,
    impratio=10.0,
    iterations=50,
    ls_iterations=50,
)

CONTACT_SOLREF = [0.004, 1.0]
CONTACT_SOLIMP = [0.95, 0.99, 0.001, 0.5, 2.0]

# Collision bits: bit 0 = the world and objects, bit 1 = the robot. Robot geoms collide with the
# world and objects but not with each other; objects collide with everything.
ROBOT_COLLISION = dict(contype=2, conaffinity=1)
WORLD_COLLISION = dict(contype=1, conaffinity=3)

# Hand skin: rubber-like fingertips and palm.
HAND_CONTACT = dict(
    condim=4,
    friction=[1.0, 0.01, 0.0001],
    solref=CONTACT_SOLREF,
    solimp=CONTACT_SOLIMP,
    **ROBOT_COLLISION,
)


def apply_solver_options(spec: mujoco.MjSpec, timestep: float) -> None:
    spec.option.timestep = timestep
    for key, value in SOLVER_OPTIONS.items():
        setattr(spec.option, key, value)
    spec.compiler.degree = False


def quat_from_axis_angle(axis: Sequence[float], angle: float) -> list[float]:
    """MuJoCo (w, x, y, z) quaternion for a rotation of `angle` rad about `axis`."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    s = np.sin(angle / 2)
    return [float(np.cos(angle / 2)), *(float(v) for v in axis * s)]


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def matrix_from_quat(q: Sequence[float]) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def quat_mul(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return out

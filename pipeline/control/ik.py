"""Velocity-level QP inverse kinematics for the UR3e with mink: hand pose target -> arm joint targets.

The QP runs on a kinematic copy of the arm + hand (no objects), so it is independent of the scene:
a FrameTask on the hand's wrist frame, a low-cost posture task for redundancy and for graceful
behaviour near singularities, joint position limits and the UR3e joint speed limits.
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import numpy as np

from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import BASE_BODY
from pipeline.sim.world import WorldLayout, build_spec

POSITION_COST = 1.0
ORIENTATION_COST = 0.5
POSTURE_COST = 1e-3
LM_DAMPING = 1e-3
SOLVER = "daqp"


class ArmIK:
    """Solves for arm joint targets that move the hand base (wrist) toward a world pose."""

    def __init__(self, hand: str, dt: float, posture: Sequence[float] = UR.HOME_Q) -> None:
        self.model = build_spec(WorldLayout(mode="arm", hand=hand), dt).compile()
        self.dt = dt
        self.configuration = mink.Configuration(self.model)
        self._arm_qadr = np.array([self.model.joint(j).qposadr[0] for j in UR.JOINT_NAMES])
        self.frame_task = mink.FrameTask(BASE_BODY, "body", position_cost=POSITION_COST, orientation_cost=ORIENTATION_COST, lm_damping=LM_DAMPING)
        self.posture_task = mink.PostureTask(self.model, cost=POSTURE_COST)
        q0 = self.model.qpos0.copy()
        q0[self._arm_qadr] = posture
        self.posture_task.set_target(q0)
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, dict(zip(UR.JOINT_NAMES, UR.JOINT_SPEED_LIMIT))),
        ]
        self._q = q0
        self.failures = 0  # solves the QP found infeasible (the arm held)

    def solve(self, q_arm: Sequence[float], target: np.ndarray, iterations: int = 1) -> np.ndarray:
        """(6,) joint targets one control period (or `iterations` periods) toward `target`.

        target: (7,) [x, y, z, qw, qx, qy, qz] world pose of the hand base.
        """
        q = self._q.copy()
        q[self._arm_qadr] = q_arm
        self.configuration.update(q)
        self.frame_task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(target[3:], dtype=float)), np.asarray(target[:3], dtype=float)))
        tasks = [self.frame_task, self.posture_task]
        for _ in range(iterations):
            try:
                v = mink.solve_ik(self.configuration, tasks, self.dt, SOLVER, damping=1e-6, limits=self.limits)
            except mink.exceptions.NoSolutionFound:  # no velocity satisfies the limits (a target far outside reach): hold
                self.failures += 1
                break
            self.configuration.integrate_inplace(v, self.dt)
        return self.configuration.q[self._arm_qadr].copy()

    def error(self, q_arm: Sequence[float], target: np.ndarray) -> tuple[float, float]:
        """(position error m, orientation error rad) of the hand base at `q_arm` against `target`."""
        q = self._q.copy()
        q[self._arm_qadr] = q_arm
        self.configuration.update(q)
        self.frame_task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(target[3:], dtype=float)), np.asarray(target[:3], dtype=float)))
        e = self.frame_task.compute_error(self.configuration)
        return float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))

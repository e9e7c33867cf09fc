"""The occlusion protocol's operator (docs/hand_vla_eval.md): a handheld operator who approaches as
usual, holds the pre-grasp while the policy grasps in view, then keeps working through the blackout:
lifts, carries sideways, rolls the hand about the fingers' axis, shakes it, and holds it still while a
downward pull acts on the object (the env's `object_load`). The operator does not wait for the hand:
the schedule is the same for every policy, so the trials stay paired.

A model of a person, not a person: minimum-jerk segments with tremor on top, like HandheldOperator.
"""

from __future__ import annotations

import numpy as np

from pipeline.config import HandVLAEvalConfig
from pipeline.control.trajectory import minimum_jerk
from pipeline.operators.handheld_operator import HandheldOperator, HandheldOperatorParams
from pipeline.sim.physics import matrix_from_quat, quat_from_axis_angle, quat_mul

SEGMENTS = ("lift", "carry", "reorient", "shake", "load")
CARRY_DIRECTION = np.array([0.0, 1.0, 0.0])  # world +y: sideways across the table


def protocol_windows(params: HandheldOperatorParams, protocol: HandVLAEvalConfig) -> tuple[tuple[float, float], tuple[float, float]]:
    """Env times [start, end) of the blackout and of the pull, for an operator whose approach takes
    `params.approach_s` (the protocol's clock starts at the pre-grasp)."""
    t0 = float(params.approach_s)
    end = t0 + protocol.visible_s + protocol.occluded_s
    return (t0 + protocol.visible_s, end), (t0 + protocol.load_start_s, end)


class DisturbanceOperator(HandheldOperator):
    """Pose target (7,) every tick through the whole protocol; `phase` is one of
    approach, grasp (the visible window), lift, carry, reorient, shake, load, done."""

    def __init__(self, params: HandheldOperatorParams, protocol: HandVLAEvalConfig, pregrasp: np.ndarray, rng: np.random.Generator, dt: float) -> None:
        super().__init__(params, pregrasp, rng, dt)
        self.protocol = protocol
        pr = protocol
        t0 = self.clock_start_s + pr.visible_s
        durations = (pr.lift_s, pr.carry_s, pr.reorient_s, pr.shake_s, self.end_s - (t0 + pr.lift_s + pr.carry_s + pr.reorient_s + pr.shake_s))
        self._starts = t0 + np.concatenate([[0.0], np.cumsum(durations[:-1])])
        self._durations = durations
        lifted = self.target.copy()
        lifted[2] += pr.lift_m
        carried = lifted.copy()
        carried[:3] += pr.carry_m * CARRY_DIRECTION
        self._waypoints = {"lift": (self.target, lifted), "carry": (lifted, carried)}
        fingers = matrix_from_quat(self.target[3:])[:, 2]  # the hand's z axis: along the fingers
        self._roll_axis = fingers / np.linalg.norm(fingers)
        self._carried = carried

    @property
    def clock_start_s(self) -> float:
        """Env time at which the operator reaches the pre-grasp: the protocol's clock starts."""
        return float(self.p.approach_s)

    @property
    def end_s(self) -> float:
        return self.clock_start_s + self.protocol.visible_s + self.protocol.occluded_s

    @property
    def occlusion_window(self) -> tuple[float, float]:
        """Env times [start, end) during which every image the policy reads is black."""
        return protocol_windows(self.p, self.protocol)[0]

    @property
    def load_window(self) -> tuple[float, float]:
        """Env times [start, end) of the downward pull on the object."""
        return protocol_windows(self.p, self.protocol)[1]

    @property
    def phase(self) -> str:
        t = self.t
        if t < self.clock_start_s:
            return "approach"
        if t >= self.end_s - 1e-9:
            return "done"
        if t < self._starts[0]:
            return "grasp"
        return SEGMENTS[int(np.searchsorted(self._starts, t, side="right")) - 1]

    def step(self, hand_closed: bool = False) -> np.ndarray:
        """Pose target for this tick (`hand_closed` is ignored: the schedule is fixed)."""
        phase, t = self.phase, self.t
        if phase == "approach":
            return super().step(hand_closed)
        if phase in ("grasp", "done"):
            pose = self.target.copy() if phase == "grasp" else self._pose_at("load", 1.0)
        else:
            k = SEGMENTS.index(phase)
            pose = self._pose_at(phase, (t - self._starts[k]) / self._durations[k])
        pose[:3] += self.tremor(t)
        self.t += self.dt
        return pose

    def _pose_at(self, phase: str, s: float) -> np.ndarray:
        s = float(np.clip(s, 0.0, 1.0))
        if phase in self._waypoints:
            a, b = self._waypoints[phase]
            return self._blend(a, b, minimum_jerk(s))
        pose = self._carried.copy()
        angle = np.radians(self.protocol.reorient_deg) * (minimum_jerk(s) if phase == "reorient" else 1.0)
        pose[3:] = quat_mul(quat_from_axis_angle(self._roll_axis, angle), self._carried[3:])
        if phase == "shake":
            pose[2] += self.protocol.shake_m * np.sin(2 * np.pi * self.protocol.shake_hz * (self.t - self._starts[3]))
        return pose

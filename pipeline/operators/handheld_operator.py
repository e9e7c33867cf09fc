"""Simulated handheld operator: a person holding the hand, moving it to a pre-grasp, waiting for the
fingers to close, lifting and holding (the paper's handheld grasp setup).

A model, not a person: smooth minimum-jerk segments, a reaction delay before lifting once the hand
has closed, a constant misjudgement of the pre-grasp position, and tremor on top of every pose.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pipeline.control.trajectory import minimum_jerk
from pipeline.operators.tremor import Tremor

PHASES = ("approach", "grasp", "lift", "hold", "done")


@dataclass(frozen=True)
class HandheldOperatorParams:
    approach_s: float = 1.2  # duration of the reach to the pre-grasp
    approach_distance_m: float = 0.10  # start this far from the pre-grasp, along the approach direction
    approach_tilt_deg: float = 30.0  # approach direction's angle from vertical (sampled per episode)
    approach_azimuth_deg: float = 0.0
    grasp_wait_s: float = 1.0  # how long the operator waits for the fingers to close
    reaction_delay_s: float = 0.25  # before starting to lift
    lift_m: float = 0.10
    lift_s: float = 1.0
    hold_s: float = 2.0
    position_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # misjudged pre-grasp
    tremor_m: float = 0.0015
    tremor_hz: float = 8.0

    def as_dict(self) -> dict:
        return asdict(self)


def sample_params(rng: np.random.Generator, ranges: dict[str, tuple[float, float]]) -> HandheldOperatorParams:
    """One episode's operator, uniform within `ranges` (keys are HandheldOperatorParams fields;
    `position_error_m` gives the range of each component)."""
    r = {k: tuple(v) for k, v in ranges.items()}
    return HandheldOperatorParams(
        approach_s=float(rng.uniform(*r["approach_s"])),
        approach_tilt_deg=float(rng.uniform(*r["approach_tilt_deg"])),
        approach_azimuth_deg=float(rng.uniform(-180.0, 180.0)),
        grasp_wait_s=float(rng.uniform(*r["grasp_wait_s"])),
        reaction_delay_s=float(rng.uniform(*r["reaction_delay_s"])),
        position_error_m=tuple(float(v) for v in rng.uniform(*r["position_error_m"], size=3)),
        tremor_m=float(rng.uniform(*r["tremor_m"])),
        tremor_hz=float(rng.uniform(*r["tremor_hz"])),
    )


class HandheldOperator:
    """Produces the hand base pose target (7,) every tick; `phase` says what the operator is doing."""

    def __init__(self, params: HandheldOperatorParams, pregrasp: np.ndarray, rng: np.random.Generator, dt: float) -> None:
        self.p, self.dt = params, dt
        self.target = pregrasp.copy()
        self.target[:3] += np.asarray(params.position_error_m)
        tilt, az = np.radians(params.approach_tilt_deg), np.radians(params.approach_azimuth_deg)
        direction = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        self.start = self.target.copy()
        self.start[:3] += params.approach_distance_m * direction
        self.lifted = self.target.copy()
        self.lifted[2] += params.lift_m
        self.tremor = Tremor(rng, params.tremor_m, params.tremor_hz)
        self.t = 0.0
        self._t_lift: float | None = None

    @property
    def start_pose(self) -> np.ndarray:
        return self.start.copy()

    @property
    def phase(self) -> str:
        p, t = self.p, self.t
        if t < p.approach_s:
            return "approach"
        if self._t_lift is None or t < self._t_lift:
            return "grasp"
        if t < self._t_lift + p.lift_s:
            return "lift"
        if t < self._t_lift + p.lift_s + p.hold_s:
            return "hold"
        return "done"

    def step(self, hand_closed: bool) -> np.ndarray:
        """Pose target for this tick; `hand_closed` is what the operator sees of the fingers."""
        p, t = self.p, self.t
        if self._t_lift is None and t >= p.approach_s and (hand_closed or t >= p.approach_s + p.grasp_wait_s):
            self._t_lift = t + p.reaction_delay_s
        if t < p.approach_s:
            pose = self._blend(self.start, self.target, minimum_jerk(t / p.approach_s))
        elif self._t_lift is None or t < self._t_lift:
            pose = self.target.copy()
        else:
            pose = self._blend(self.target, self.lifted, minimum_jerk((t - self._t_lift) / p.lift_s))
        pose[:3] += self.tremor(t)
        self.t += self.dt
        return pose

    @staticmethod
    def _blend(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
        out = a.copy()
        out[:3] = a[:3] + (b[:3] - a[:3]) * s
        return out  # orientation is held: the operator keeps the hand's attitude

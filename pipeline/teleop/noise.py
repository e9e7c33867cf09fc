"""DART-style noise injection for demonstration collection: the arm executes a perturbed target, the
dataset records the operator's own.

Behaviour cloning from clean demonstrations never shows the policy a state off the expert's path,
so its first small error compounds (Laskey et al., "DART", 2017). Here a smooth random offset is
added to the operator's mapped hand target just before the IK: the arm drifts off the path the
operator intends, the simulated operator keeps aiming at its own path (as a person does, through the
relative mapping), and every frame's recorded target is the operator's, so the label of an off-path
state points back to the path. The offset is an Ornstein-Uhlenbeck process per axis (position, and
rotation about the world vertical) smoothed once more by the same time constant (a drift with no
jitter: at most ~0.12 of its standard deviation per 90 Hz sample), scaled by how fast the operator's target moves: none while the
operator holds still (waiting for the copilot to close or open the hand), the full amount from
`active_speed_m_s` on. Seeded: the same episode gets the same noise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pipeline.control.trajectory import apply_delta


@dataclass(frozen=True)
class NoiseParams:
    """One episode's noise (sampled per episode by the collection plan; zeros = a clean demonstration)."""

    position_m: float = 0.0  # stationary standard deviation of the offset, per horizontal axis
    vertical_m: float = 0.0  # of the vertical offset (smaller: a hand pushed down hits what it reaches for)
    yaw_rad: float = 0.0  # of the rotation about the world vertical
    correlation_s: float = 0.4  # time constant of the process: how long a drift lasts
    active_speed_m_s: float = 0.05  # target speed from which the full offset applies

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def active(self) -> bool:
        return self.position_m > 0 or self.vertical_m > 0 or self.yaw_rad > 0


class CommandNoise:
    """`noise(target, engaged)` -> the perturbed (7,) target for the IK; call once per input sample (every `dt` s)."""

    def __init__(self, params: NoiseParams, rng: np.random.Generator, dt: float) -> None:
        self.p, self.rng, self.dt = params, rng, dt
        a = self.a = float(np.exp(-dt / max(params.correlation_s, 1e-6)))
        self._scale = 1.0 / np.sqrt((1 - a) * (1 + a * a) / ((1 + a) * (1 - a * a)))  # the smoothed process's stationary std -> 1
        self._drive = np.zeros(4)  # the Ornstein-Uhlenbeck process the offset smooths
        self.state = np.zeros(4)  # x, y, z (m), yaw (rad), at unit scale
        self.offset = np.zeros(6)  # the last offset applied, [position, rotation vector] (world frame)
        self._last: np.ndarray | None = None

    def __call__(self, target: np.ndarray, engaged: bool) -> np.ndarray:
        target = np.asarray(target, dtype=float)
        speed = 0.0 if self._last is None else float(np.linalg.norm(target[:3] - self._last)) / self.dt
        self._last = target[:3].copy()
        self._drive = self.a * self._drive + np.sqrt(1 - self.a**2) * self.rng.standard_normal(4)
        self.state = self.a * self.state + (1 - self.a) * self._scale * self._drive
        self.offset = np.zeros(6)
        if not engaged or not self.p.active:
            return target
        scale = min(1.0, speed / self.p.active_speed_m_s)
        self.offset[:3] = self.state[:3] * np.array([self.p.position_m, self.p.position_m, self.p.vertical_m]) * scale
        self.offset[5] = self.state[3] * self.p.yaw_rad * scale
        return apply_delta(target, self.offset)

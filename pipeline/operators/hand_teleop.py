"""Simulated human hand teleoperation: the operator's hand pose, retargeted to the hand's finger joints,
as a data glove or hand tracker would send it. No tactile feedback reaches the operator.

A model of the person: a reaction delay, a closing movement with human timing (minimum jerk over a
sampled duration), a closure level chosen by eye (sometimes too little: the grasp fails, as real
teleop grasps do), per-finger variation around the closing synergy, and joint-space tremor/noise
from the tracker.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from pipeline.control.trajectory import minimum_jerk
from pipeline.seeding import rng as named_rng
from pipeline.sim.hands.spec import HandSpec


@dataclass(frozen=True)
class HandTeleopParams:
    reaction_delay_s: float = 0.2
    close_s: float = 0.7  # duration of the human closing movement
    closure: float = 0.9  # how far along open -> closed the operator closes (0..1)
    finger_variation: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)  # per-finger offset on closure
    thumb_lag_s: float = 0.1
    tracking_noise_rad: float = 0.02
    tremor_rad: float = 0.02
    tremor_hz: float = 6.0

    def as_dict(self) -> dict:
        return asdict(self)


def sample_params(rng: np.random.Generator, ranges: dict[str, tuple[float, float]], n_fingers: int = 5) -> HandTeleopParams:
    r = {k: tuple(v) for k, v in ranges.items()}
    return HandTeleopParams(
        reaction_delay_s=float(rng.uniform(*r["reaction_delay_s"])),
        close_s=float(rng.uniform(*r["close_s"])),
        closure=float(rng.uniform(*r["closure"])),
        finger_variation=tuple(float(v) for v in rng.uniform(*r["finger_variation"], size=n_fingers)),
        thumb_lag_s=float(rng.uniform(*r["thumb_lag_s"])),
        tracking_noise_rad=float(rng.uniform(*r["tracking_noise_rad"])),
        tremor_rad=float(rng.uniform(*r["tremor_rad"])),
        tremor_hz=float(rng.uniform(*r["tremor_hz"])),
    )


def make_policy(hand: HandSpec, dt: float, seed: int = 0, params: HandTeleopParams | None = None) -> HandTeleoperator:
    """Registry factory (`hand_teleop`): the simulated hand teleoperator, its noise seeded by `seed`."""
    return HandTeleoperator(hand, params or HandTeleopParams(), named_rng(seed, "hand_teleop"), dt)


class HandTeleoperator:
    """A HandPolicy driven by the simulated operator: `reset()` at grasp start, `act(obs)` per tick."""

    name = "hand_teleop"

    def __init__(self, hand: HandSpec, params: HandTeleopParams, rng: np.random.Generator, dt: float) -> None:
        self.hand, self.p, self.dt, self.rng = hand, params, dt, rng
        self._open = hand.open_targets()
        self._closed = hand.closed_targets()
        finger_of = {j.name: i for i, f in enumerate(hand.fingers) for s in f.segments for j in s.joints}
        self._finger = np.array([finger_of[a.joint] for a in hand.actuators])
        self._thumb = np.array([hand.fingers[i].name == "thumb" for i in self._finger])
        self._phase = rng.uniform(0, 2 * np.pi, size=len(hand.actuators))
        self._lo, self._hi = np.minimum(self._open, self._closed), np.maximum(self._open, self._closed)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Start a new closing movement; `seed` re-seeds the tracker noise (None: the stream goes on)."""
        self.t = 0.0
        if seed is not None:
            self.rng = named_rng(seed, "hand_teleop")

    def act(self, obs: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """(n_act,) joint targets; the observation is ignored (the operator feels no touch)."""
        p = self.p
        start = p.reaction_delay_s + np.where(self._thumb, p.thumb_lag_s, 0.0)
        progress = np.array([minimum_jerk((self.t - s) / p.close_s) for s in start])
        level = np.clip(p.closure + np.asarray(p.finger_variation)[self._finger], 0.0, 1.0)
        q = self._open + (self._closed - self._open) * progress * level
        q += p.tremor_rad * np.sin(2 * np.pi * p.tremor_hz * self.t + self._phase)
        q += self.rng.normal(0.0, p.tracking_noise_rad, size=q.shape)
        self.t += self.dt
        return np.clip(q, self._lo, self._hi)

"""The paper's force-adaptive grasp controller: q_c(i) = q_m(i) + q(0) e^{-k f_z(i)} per finger i.

Symbols in this implementation:
- i: a finger (thumb, index, middle, ring, little); each finger owns its joints of the hand.
- q_m(i): the measured positions of finger i's joints (rad), read every control tick.
- q(0): the lead (rad) of the command over the measured joints along finger i's closing synergy direction d(i)
  (the unit vector from the open to the closed power-grasp pose of that finger's joints), scaled
  per finger by s(i). With no contact the command leads the finger by q(0): fast closure.
- f_z(i): the normal force on finger i's fingertip pad (N): the sum of the taxel normal components.
- k: force sensitivity (1/N). As f_z grows the step e^{-k f_z} shrinks, so closure slows and the
  servo's remaining error (hence the grip force) settles where the step balances the contact:
  a stable grasp whose force is set by q(0), k and the servo stiffness.
- thumb lag: the thumb starts closing this many seconds after the fingers (the closing synergy).
The command is clipped to each joint's range and never past the closed pose.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from pipeline.sim.hands.spec import HandSpec


@dataclass(frozen=True)
class ForceAdaptiveParams:
    """One parameterised demonstration's controller settings."""

    q0: float = 0.8  # rad, how far the command leads the finger with no contact
    k: float = 0.05  # 1/N, force sensitivity
    finger_scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0)  # s(i) per finger, spec order
    thumb_lag_s: float = 0.2

    def as_dict(self) -> dict:
        return asdict(self)


class ForceAdaptiveController:
    """A HandPolicy (pipeline/control/slots.py): `reset()` when the grasp starts, then `act(obs)` every
    tick; it reads `hand_qpos` and `tactile_raw`."""

    name = "force_adaptive"

    def __init__(self, hand: HandSpec, params: ForceAdaptiveParams, dt: float) -> None:
        self.hand, self.params, self.dt = hand, params, dt
        if len(params.finger_scale) != len(hand.fingers):
            raise ValueError(f"finger_scale has {len(params.finger_scale)} entries, hand {hand.name} has {len(hand.fingers)} fingers")
        joints = [a.joint for a in hand.actuators]
        open_q = hand.open_targets()
        closed_q = hand.closed_targets()
        self._open, self._closed = open_q, closed_q
        self._finger_of = np.array([_finger_index(hand, j) for j in joints])
        self._direction = np.zeros(len(joints))
        for f in range(len(hand.fingers)):
            m = self._finger_of == f
            delta = closed_q[m] - open_q[m]
            norm = np.linalg.norm(delta)
            self._direction[m] = delta / norm if norm > 0 else 0.0
        self._is_thumb = np.array([hand.fingers[f].name == "thumb" for f in self._finger_of])
        self._lo = np.minimum(open_q, closed_q)
        self._hi = np.maximum(open_q, closed_q)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Restart the thumb-lag clock (the controller draws nothing random: `seed` is unused)."""
        self.t = 0.0

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """(n_act,) joint targets from the measured joints `hand_qpos` (n_act,) and `tactile_raw` (5, R, C, 3)."""
        q_measured = obs["hand_qpos"]
        f_z = obs["tactile_raw"][..., 0].reshape(len(self.hand.fingers), -1).sum(axis=1)  # (5,) N
        scale = np.asarray(self.params.finger_scale)[self._finger_of]
        step = self.params.q0 * scale * np.exp(-self.params.k * f_z[self._finger_of])
        step = np.where(self._is_thumb & (self.t < self.params.thumb_lag_s), 0.0, step)
        self.t += self.dt
        target = np.where(step > 0, q_measured + step * self._direction, q_measured)
        # hold joints not moving along the synergy (direction 0) at their open pose
        target = np.where(self._direction == 0, self._open, target)
        return np.clip(target, self._lo, self._hi)


def _finger_index(hand: HandSpec, joint: str) -> int:
    for i, f in enumerate(hand.fingers):
        if any(j.name == joint for s in f.segments for j in s.joints):
            return i
    raise KeyError(f"joint {joint!r} belongs to no finger of hand {hand.name}")


def make_policy(hand: HandSpec, dt: float, seed: int = 0, params: ForceAdaptiveParams | None = None) -> ForceAdaptiveController:
    """Registry factory (`force_adaptive`): the controller with `params` (default settings if None)."""
    return ForceAdaptiveController(hand, params or ForceAdaptiveParams(), dt)


def sample_params(rng: np.random.Generator, ranges: dict[str, tuple[float, float]], n_fingers: int = 5) -> ForceAdaptiveParams:
    """Parameters of one demonstration, uniform within `ranges` (keys: q0, k, finger_scale, thumb_lag_s)."""
    return ForceAdaptiveParams(
        q0=float(rng.uniform(*ranges["q0"])),
        k=float(rng.uniform(*ranges["k"])),
        finger_scale=tuple(float(v) for v in rng.uniform(*ranges["finger_scale"], size=n_fingers)),
        thumb_lag_s=float(rng.uniform(*ranges["thumb_lag_s"])),
    )

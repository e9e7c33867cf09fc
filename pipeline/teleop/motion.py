"""Human-like motion primitives: minimum-jerk segments and band-limited tremor."""

from __future__ import annotations

import numpy as np


def minimum_jerk(t: float) -> float:
    """Position profile s(t) in [0, 1] of a minimum-jerk reach for normalised time t in [0, 1]."""
    t = min(max(t, 0.0), 1.0)
    return 10 * t**3 - 15 * t**4 + 6 * t**5


class Tremor:
    """Physiological tremor: a sum of a few sinusoids around `freq_hz` with random phases, (3,) m."""

    def __init__(self, rng: np.random.Generator, amplitude_m: float, freq_hz: float, n: int = 3) -> None:
        self.amplitude = amplitude_m
        self.freqs = freq_hz * rng.uniform(0.7, 1.3, size=n)
        self.phases = rng.uniform(0, 2 * np.pi, size=(n, 3))
        self.weights = rng.dirichlet(np.ones(n))

    def __call__(self, t: float) -> np.ndarray:
        waves = np.sin(2 * np.pi * self.freqs[:, None] * t + self.phases)  # (n, 3)
        return self.amplitude * (self.weights[:, None] * waves).sum(axis=0)


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """(4,) unit quaternion [w, x, y, z] a fraction `s` of the way from q0 to q1 along the shorter arc."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    dot = float(q0 @ q1)
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:  # nearly equal: linear blend is exact enough and avoids dividing by sin(0)
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(dot)
    return (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)

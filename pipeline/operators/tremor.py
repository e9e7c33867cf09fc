"""Physiological tremor of a simulated operator's hand: a few sinusoids around one frequency."""

from __future__ import annotations

import numpy as np


class Tremor:
    """A sum of a few sinusoids around `freq_hz` with random phases, (3,) m."""

    def __init__(self, rng: np.random.Generator, amplitude_m: float, freq_hz: float, n: int = 3) -> None:
        self.amplitude = amplitude_m
        self.freqs = freq_hz * rng.uniform(0.7, 1.3, size=n)
        self.phases = rng.uniform(0, 2 * np.pi, size=(n, 3))
        self.weights = rng.dirichlet(np.ones(n))

    def __call__(self, t: float) -> np.ndarray:
        waves = np.sin(2 * np.pi * self.freqs[:, None] * t + self.phases)  # (n, 3)
        return self.amplitude * (self.weights[:, None] * waves).sum(axis=0)

"""DART noise: a smooth, seeded offset on the executed target, none while the operator holds still or
disengaged, about its standard deviation while the operator moves, vertical smaller than horizontal."""

from __future__ import annotations

import numpy as np

from pipeline.teleop.noise import CommandNoise, NoiseParams

PALM_DOWN = np.array([0.5, -0.5, 0.5, -0.5])
DT = 1 / 90


def _run(params: NoiseParams, speed_m_s: float, seed: int = 0, n: int = 3000, engaged: bool = True) -> np.ndarray:
    noise = CommandNoise(params, np.random.default_rng(seed), DT)
    offsets = []
    for k in range(n):
        target = np.array([0.05 + speed_m_s * k * DT, 0.0, 0.2, *PALM_DOWN])
        out = noise(target, engaged)
        offsets.append(out[:3] - target[:3])
        np.testing.assert_allclose(noise.offset[:3], offsets[-1], atol=1e-12)  # what the arm slot records
    return np.array(offsets)


def test_the_offset_has_its_standard_deviation_while_moving():
    moving = _run(NoiseParams(position_m=0.01, vertical_m=0.003, yaw_rad=0.02), speed_m_s=0.2)
    std = moving[200:].std(axis=0)
    assert 0.006 < std[0] < 0.014 and 0.006 < std[1] < 0.014 and 0.0015 < std[2] < 0.0045
    assert np.abs(np.diff(moving, axis=0)).max() < 0.003  # smooth: a drift, not a jitter


def test_no_offset_while_still_disengaged_or_clean():
    assert np.abs(_run(NoiseParams(position_m=0.01), speed_m_s=0.0)).max() == 0.0
    assert np.abs(_run(NoiseParams(position_m=0.01), speed_m_s=0.2, engaged=False)).max() == 0.0
    assert np.abs(_run(NoiseParams(), speed_m_s=0.2)).max() == 0.0


def test_seeded():
    p = NoiseParams(position_m=0.01)
    np.testing.assert_array_equal(_run(p, 0.2, seed=3, n=200), _run(p, 0.2, seed=3, n=200))
    assert not np.array_equal(_run(p, 0.2, seed=3, n=200), _run(p, 0.2, seed=4, n=200))

"""Simulated operators: smooth human-like motion, phases in order, hand teleop without feedback."""

import numpy as np
import pytest

from pipeline.control.trajectory import minimum_jerk
from pipeline.operators.hand_teleop import HandTeleoperator, HandTeleopParams
from pipeline.operators.handheld_operator import HandheldOperator, HandheldOperatorParams
from pipeline.sim.hand import hand_spec

DT = 1 / 30
PREGRASP = np.array([0.05, 0.0, 0.1, 0.5, -0.5, 0.5, -0.5])


def test_minimum_jerk_profile():
    assert minimum_jerk(0.0) == 0.0 and minimum_jerk(1.0) == 1.0 and minimum_jerk(0.5) == pytest.approx(0.5)
    ts = np.linspace(0, 1, 101)
    v = np.diff([minimum_jerk(t) for t in ts])
    assert (v >= 0).all() and v[0] < v[50] > v[-1]  # starts and ends at rest


def test_handheld_operator_phases_and_smoothness():
    op = HandheldOperator(HandheldOperatorParams(tremor_m=0.0), PREGRASP, np.random.default_rng(0), DT)
    poses, phases = [], []
    while op.phase != "done":
        phases.append(op.phase)
        poses.append(op.step(hand_closed=op.t > 1.6))
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ["approach", "grasp", "lift", "hold"]
    z = np.array(poses)[:, 2]
    assert z[len(z) // 2] < z[0] and z[-1] == pytest.approx(PREGRASP[2] + 0.10, abs=1e-6)
    speed = np.linalg.norm(np.diff(np.array(poses)[:, :3], axis=0), axis=1) / DT
    assert speed.max() < 0.3  # m/s: human-like, no jumps


def test_operator_waits_then_reacts():
    p = HandheldOperatorParams(reaction_delay_s=0.3, grasp_wait_s=5.0, tremor_m=0.0)
    op = HandheldOperator(p, PREGRASP, np.random.default_rng(0), DT)
    while op.phase in ("approach", "grasp") and op.t < p.approach_s + 1.0:
        op.step(hand_closed=False)
    assert op.phase == "grasp"  # the hand has not closed: the operator keeps waiting
    t_closed = op.t
    while op.phase == "grasp":
        op.step(hand_closed=True)
    assert op.t - t_closed == pytest.approx(0.3, abs=DT + 1e-9)


def test_hand_teleop_closes_to_its_level_and_ignores_touch():
    hand = hand_spec("xhand")
    params = HandTeleopParams(closure=0.6, tracking_noise_rad=0.0, tremor_rad=0.0)
    a = HandTeleoperator(hand, params, np.random.default_rng(0), DT)
    b = HandTeleoperator(hand, params, np.random.default_rng(0), DT)
    touch = np.ones((5, 10, 12, 3), dtype=np.float32)
    for _ in range(60):
        qa, qb = a.act(None), b.act({"tactile_raw": touch})
    np.testing.assert_allclose(qa, qb)
    open_q = np.array([hand.open_pose[x.name] for x in hand.actuators])
    closed_q = np.array([hand.closed_pose[x.name] for x in hand.actuators])
    np.testing.assert_allclose(qa, open_q + 0.6 * (closed_q - open_q), atol=1e-9)

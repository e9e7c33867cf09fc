"""Operator time model: fatigue, throughput in closed form, re-attempts, determinism, DoF, input checks, labelling."""

import math

import numpy as np
import pytest

from pipeline.config import OperatorTimeModel
from pipeline.errors import ConfigError
from pipeline.operators.workload import (
    ARM_DOF,
    SOURCE,
    Attempt,
    WorkloadInputError,
    commanded_dof,
    compare,
    fatigue_factor,
    simulate_session,
    workload,
)
from pipeline.sim.hand import hand_spec

FULL_TELEOP_DOF = commanded_dof(hand_spec("xhand"), full_teleop=True)

NO_FATIGUE = OperatorTimeModel(reset_s=12.0, retry_overhead_s=6.0, max_attempts=3, fatigue_per_hour_per_dof=0.0)


def pool(n_success: int, n_fail: int, duration_s: float = 20.0, dof: int = ARM_DOF, active_s: float | None = None):
    a = duration_s if active_s is None else active_s
    return [Attempt(duration_s, True, a, dof)] * n_success + [Attempt(duration_s, False, a, dof)] * n_fail


def varied_pool(rng: np.random.Generator, n: int, p_success: float, dof: int, active_fraction: float):
    d = rng.uniform(12.0, 30.0, size=n)
    return [Attempt(float(x), bool(rng.random() < p_success), float(x) * active_fraction, dof) for x in d]


def test_fatigue_is_one_at_start_and_grows_with_time_and_dof():
    m = OperatorTimeModel()
    assert fatigue_factor(m, 0.0, ARM_DOF) == 1.0 and fatigue_factor(m, 0.0, FULL_TELEOP_DOF) == 1.0
    assert 1.0 < fatigue_factor(m, 0.5, ARM_DOF) < fatigue_factor(m, 1.0, ARM_DOF) < fatigue_factor(m, 2.0, ARM_DOF)
    assert fatigue_factor(m, 1.0, ARM_DOF) < fatigue_factor(m, 1.0, FULL_TELEOP_DOF)
    assert fatigue_factor(m, 1.0, 18) == pytest.approx(1.0 + m.fatigue_per_hour_per_dof * 18)
    assert 1.0 < fatigue_factor(m, 1.0, FULL_TELEOP_DOF) < 1.25  # one hour changes execution by some percent
    assert fatigue_factor(NO_FATIGUE, 5.0, FULL_TELEOP_DOF) == 1.0


@pytest.mark.parametrize("hours", [0.5, 1.0, 3.0])
def test_all_success_no_fatigue_matches_closed_form(hours):
    out = simulate_session(pool(1, 0, duration_s=20.0), NO_FATIGUE, hours, np.random.default_rng(0))
    assert out["trajectories_per_hour"] == pytest.approx(3600.0 / (20.0 + 12.0), rel=1e-9)
    assert out["mean_time_per_trajectory_s"] == pytest.approx(32.0)
    assert abs(out["trajectories"] - hours * 3600.0 / 32.0) < 1.0  # the last trajectory is finished, not cut
    assert out["attempts"] == out["trajectories"] and out["failed_attempts"] == out["given_up"] == 0
    split = out["time_split_s"]
    assert split["reattempts"] == 0.0
    assert split["execution"] == pytest.approx(20.0 * out["trajectories"])
    assert split["reset"] == pytest.approx(12.0 * out["trajectories"])
    assert out["fatigue_end"] == 1.0


def test_failures_cost_reattempts_and_lower_throughput():
    rng_seed = 3
    ok = simulate_session(pool(4, 0), NO_FATIGUE, 2.0, np.random.default_rng(rng_seed))
    half = simulate_session(pool(2, 2), NO_FATIGUE, 2.0, np.random.default_rng(rng_seed))
    assert half["trajectories_per_hour"] < ok["trajectories_per_hour"]
    assert half["time_split_s"]["reattempts"] > 0.0 and half["attempts"] > half["trajectories"]
    assert half["given_up"] > 0  # with p = 0.5 and 3 attempts, 1 in 8 trajectories is abandoned
    split = half["time_split_s"]
    assert sum(split.values()) == pytest.approx(half["operator_time_s"])
    # without retries every failure is an abandoned trajectory and there is no re-attempt time
    once = OperatorTimeModel(reset_s=12.0, retry_overhead_s=6.0, max_attempts=1, fatigue_per_hour_per_dof=0.0)
    single = simulate_session(pool(2, 2), once, 2.0, np.random.default_rng(rng_seed))
    assert single["time_split_s"]["reattempts"] == 0.0 and single["given_up"] == single["failed_attempts"] > 0


def test_pool_that_never_succeeds_keeps_nothing():
    out = simulate_session(pool(0, 3), NO_FATIGUE, 0.5, np.random.default_rng(0))
    assert out["trajectories"] == 0 and out["trajectories_per_hour"] == 0.0
    assert out["mean_time_per_trajectory_s"] is None
    assert out["attempts"] == NO_FATIGUE.max_attempts * out["given_up"]
    w = workload(pool(0, 3), NO_FATIGUE, 1.0)
    assert w["p_kept"] == 0.0 and w["workload_index"] is None and w["active_s_per_trajectory"] is None


def test_deterministic_for_a_seed():
    attempts = varied_pool(np.random.default_rng(7), 40, 0.7, ARM_DOF, 0.9)
    m = OperatorTimeModel()
    a = simulate_session(attempts, m, 1.0, np.random.default_rng(11))
    b = simulate_session(attempts, m, 1.0, np.random.default_rng(11))
    c = simulate_session(attempts, m, 1.0, np.random.default_rng(12))
    assert a == b and a != c
    full = varied_pool(np.random.default_rng(8), 40, 0.5, FULL_TELEOP_DOF, 1.0)
    assert compare(attempts, full, m, 1.0, seed=5) == compare(attempts, full, m, 1.0, seed=5)


def test_more_dof_means_lower_throughput_all_else_equal():
    m = OperatorTimeModel()  # default fatigue > 0
    shared = simulate_session(pool(3, 1, dof=ARM_DOF), m, 2.0, np.random.default_rng(0))
    full = simulate_session(pool(3, 1, dof=FULL_TELEOP_DOF), m, 2.0, np.random.default_rng(0))
    assert full["trajectories_per_hour"] < shared["trajectories_per_hour"]
    assert full["fatigue_end"] > shared["fatigue_end"] > 1.0
    per_attempt = {k: v["time_split_s"]["execution"] / v["attempts"] for k, v in (("shared", shared), ("full", full))}
    assert per_attempt["full"] > per_attempt["shared"]


def test_workload_expectations_and_dof_weighting():
    m = OperatorTimeModel(max_attempts=3)
    w = workload(pool(1, 1, duration_s=20.0, active_s=15.0), m, 1.0)
    p, p_kept = 0.5, 1 - 0.5**3
    assert w["success_rate"] == p and w["p_kept"] == pytest.approx(p_kept)
    assert w["attempts_per_kept_trajectory"] == pytest.approx((p_kept / p) / p_kept)
    assert w["active_fraction"] == pytest.approx(0.75)
    assert w["active_s_per_trajectory"] == pytest.approx(15.0 * 2.0)
    assert w["workload_index"] == pytest.approx(ARM_DOF * 30.0)
    assert w["fatigue_end"] == pytest.approx(fatigue_factor(m, 1.0, ARM_DOF))
    full = workload(pool(1, 1, duration_s=20.0, active_s=15.0, dof=FULL_TELEOP_DOF), m, 1.0)
    assert full["workload_index"] == pytest.approx(3 * w["workload_index"])
    assert full["fatigue_end"] > w["fatigue_end"]


def test_workload_expectation_agrees_with_simulated_session():
    attempts = varied_pool(np.random.default_rng(1), 50, 0.6, ARM_DOF, 0.8)
    w = workload(attempts, NO_FATIGUE, 8.0)
    s = simulate_session(attempts, NO_FATIGUE, 8.0, np.random.default_rng(2))
    assert s["attempts"] / s["trajectories"] == pytest.approx(w["attempts_per_kept_trajectory"], rel=0.08)


def test_compare_labels_source_and_reflects_named_mechanisms():
    gen = np.random.default_rng(0)
    shared = varied_pool(gen, 60, 0.85, ARM_DOF, 0.85)  # hand autonomous: fewer DoF, higher success
    full = varied_pool(gen, 60, 0.65, FULL_TELEOP_DOF, 1.0)  # operator drives arm and fingers
    out = compare(shared, full, OperatorTimeModel(), 1.0, seed=0)
    assert out["source"] == SOURCE and "not measured on people" in out["source"]
    assert out["shared"]["dof"] == ARM_DOF and out["full"]["dof"] == FULL_TELEOP_DOF
    assert out["ratio_trajectories_per_hour"] == pytest.approx(
        out["shared"]["trajectories_per_hour"] / out["full"]["trajectories_per_hour"]
    )
    assert out["ratio_trajectories_per_hour"] > 1.0
    assert out["full"]["workload"]["workload_index"] > out["shared"]["workload"]["workload_index"]
    assert out["full"]["fatigue_end"] > out["shared"]["fatigue_end"]
    assert out["model"] == OperatorTimeModel().as_dict()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"duration_s": -1.0, "success": True, "active_s": 0.0, "dof": 6}, "duration_s"),
        ({"duration_s": 0.0, "success": True, "active_s": 0.0, "dof": 6}, "duration_s"),
        ({"duration_s": math.nan, "success": True, "active_s": 0.0, "dof": 6}, "duration_s"),
        ({"duration_s": 10.0, "success": True, "active_s": -0.1, "dof": 6}, "active_s"),
        ({"duration_s": 10.0, "success": True, "active_s": 11.0, "dof": 6}, "exceeds"),
        ({"duration_s": 10.0, "success": True, "active_s": 5.0, "dof": 0}, "dof"),
        ({"duration_s": 10.0, "success": 1, "active_s": 5.0, "dof": 6}, "success"),
    ],
)
def test_bad_attempt_is_a_clear_error(kwargs, match):
    with pytest.raises(WorkloadInputError, match=match):
        Attempt(**kwargs)


def test_bad_pool_hours_and_model_are_clear_errors():
    m = OperatorTimeModel()
    g = np.random.default_rng(0)
    with pytest.raises(WorkloadInputError, match="empty"):
        simulate_session([], m, 1.0, g)
    with pytest.raises(WorkloadInputError, match="empty"):
        workload([], m, 1.0)
    with pytest.raises(WorkloadInputError, match="mixes commanded DoF"):
        simulate_session(pool(1, 0, dof=6) + pool(1, 0, dof=18), m, 1.0, g)
    for hours in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(WorkloadInputError, match="hours"):
            simulate_session(pool(1, 0), m, hours, g)
        with pytest.raises(WorkloadInputError, match="hours"):
            compare(pool(1, 0), pool(1, 0, dof=18), m, hours, seed=0)
    with pytest.raises(WorkloadInputError, match="session_h"):
        fatigue_factor(m, -0.1, 6)
    for field, value in (("reset_s", -1.0), ("retry_overhead_s", -0.5), ("fatigue_per_hour_per_dof", -0.01),
                         ("max_attempts", 0), ("max_attempts", 2.5)):
        with pytest.raises(ConfigError, match=field):
            OperatorTimeModel(**{field: value})
    assert issubclass(WorkloadInputError, ValueError) and issubclass(ConfigError, ValueError)


def test_commanded_dof_follows_the_hand():
    assert commanded_dof(hand_spec("xhand"), full_teleop=False) == ARM_DOF == 6
    assert commanded_dof(hand_spec("xhand"), full_teleop=True) == 18
    assert commanded_dof(hand_spec("coupled6"), full_teleop=True) == 12  # the coupled hand: 6 actuated joints

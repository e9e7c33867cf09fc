"""Operator time per trajectory and workload from attempts measured in simulation (docs/operator_model.md)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.config import OperatorTimeModel
from pipeline.errors import DexcopilotError
from pipeline.seeding import rng as named_rng
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.ur3e_constants import JOINTS as ARM_JOINTS

SOURCE = "simulated operator model (pipeline/operators/workload.py); not measured on people"
ARM_DOF = len(ARM_JOINTS)  # the UR3e's joints: what the operator commands under shared autonomy
SESSION_STREAM = "operator_session"  # the seeding stream compare() draws attempts from, for both conditions


class WorkloadInputError(DexcopilotError, ValueError):
    """An attempt record, an attempt pool or a session length that the operator model cannot use."""


@dataclass(frozen=True)
class Attempt:
    """One simulated attempt, as measured by a collection run."""

    duration_s: float  # execution time in simulation: operator engages -> release or give-up
    success: bool
    active_s: float  # time the operator was actively commanding (clutch engaged); <= duration_s
    dof: int  # DoF the operator commanded: ARM_DOF (shared autonomy) or FULL_TELEOP_DOF (full teleop)

    def __post_init__(self) -> None:
        # `not x > 0` also rejects NaN, which would otherwise stall or poison the session clock
        if not (isinstance(self.duration_s, numbers.Real) and math.isfinite(self.duration_s) and self.duration_s > 0):
            raise WorkloadInputError(f"Attempt.duration_s must be a finite number > 0 s, got {self.duration_s!r}")
        if not (isinstance(self.active_s, numbers.Real) and math.isfinite(self.active_s) and self.active_s >= 0):
            raise WorkloadInputError(f"Attempt.active_s must be a finite number >= 0 s, got {self.active_s!r}")
        if self.active_s > self.duration_s + 1e-9:
            raise WorkloadInputError(
                f"Attempt.active_s ({self.active_s!r}) exceeds duration_s ({self.duration_s!r}): "
                "the operator cannot command for longer than the attempt lasted"
            )
        if isinstance(self.dof, bool) or not isinstance(self.dof, numbers.Integral) or self.dof < 1:
            raise WorkloadInputError(f"Attempt.dof must be an integer >= 1, got {self.dof!r}")
        if not isinstance(self.success, (bool, np.bool_)):
            raise WorkloadInputError(f"Attempt.success must be a bool, got {self.success!r}")


def commanded_dof(hand: HandSpec, full_teleop: bool) -> int:
    """DoF the operator commands: the arm's under shared autonomy, plus every actuated hand joint
    under full teleoperation (Xhand: 6 + 12 = 18; coupled6: 6 + 6 = 12)."""
    return ARM_DOF + (hand.n_actuators if full_teleop else 0)


def fatigue_factor(model: OperatorTimeModel, session_h: float, dof: int) -> float:
    """Execution-time multiplier after `session_h` hours of collecting while commanding `dof` DoF:
    1 + fatigue_per_hour_per_dof * dof * session_h (linear; >= 1; exactly 1 at the start of a session)."""
    if not (isinstance(session_h, numbers.Real) and math.isfinite(session_h) and session_h >= 0):
        raise WorkloadInputError(f"session_h must be a finite number >= 0 h, got {session_h!r}")
    if isinstance(dof, bool) or not isinstance(dof, numbers.Integral) or dof < 1:
        raise WorkloadInputError(f"dof must be an integer >= 1, got {dof!r}")
    return 1.0 + model.fatigue_per_hour_per_dof * int(dof) * float(session_h)


def simulate_session(
    attempts: Sequence[Attempt], model: OperatorTimeModel, hours: float, rng: np.random.Generator
) -> dict:
    """One person collecting for `hours` with the interface the attempts were measured on.

    Trajectories are started while the session clock is below `hours`; the one under way at the end is finished
    (a person does not walk away mid-trajectory), so `operator_time_s` can overshoot `hours` by one trajectory and
    `trajectories_per_hour` is successes per hour of operator time actually spent, not a count truncated at the end.
    Each attempt is drawn with replacement from the measured pool and its duration multiplied by the fatigue factor
    at the moment it starts; a failure is retried (retry_overhead_s + another draw) up to max_attempts; every
    trajectory, kept or given up, ends with a reset.
    """
    pool = _check_pool(attempts)
    _check_hours(hours)
    dof = pool[0].dof
    durations = np.array([a.duration_s for a in pool], dtype=float)
    successes = np.array([a.success for a in pool], dtype=bool)
    end_s = float(hours) * 3600.0

    t = execution_s = reattempt_s = reset_s = 0.0
    kept = given_up = n_attempts = n_failed = 0
    while t < end_s:
        for k in range(model.max_attempts):
            i = int(rng.integers(len(pool)))
            run_s = durations[i] * fatigue_factor(model, t / 3600.0, dof)
            if k == 0:
                execution_s += run_s
                t += run_s
            else:  # a re-attempt: the recovery before it and its own execution are both re-attempt cost
                reattempt_s += model.retry_overhead_s + run_s
                t += model.retry_overhead_s + run_s
            n_attempts += 1
            if successes[i]:
                kept += 1
                break
            n_failed += 1
        else:
            given_up += 1
        reset_s += model.reset_s
        t += model.reset_s

    operator_h = t / 3600.0
    return {
        "dof": dof,
        "hours": float(hours),
        "trajectories": kept,  # successful trajectories: what the collection keeps
        "given_up": given_up,  # trajectories abandoned after max_attempts failures
        "attempts": n_attempts,
        "failed_attempts": n_failed,
        "operator_time_s": t,
        "time_split_s": {"execution": execution_s, "reset": reset_s, "reattempts": reattempt_s},
        "trajectories_per_hour": kept / operator_h,
        "mean_time_per_trajectory_s": t / kept if kept else None,  # None: nothing was kept
        "fatigue_end": fatigue_factor(model, operator_h, dof),
    }


def workload(attempts: Sequence[Attempt], model: OperatorTimeModel, session_h: float) -> dict:
    """Operator workload of one interface, in expectation over the measured pool (no sampling).

    Per kept trajectory the operator makes E[attempts] / P(kept) attempts, where with per-attempt success p and
    m = max_attempts: P(kept) = 1 - (1 - p)^m and E[attempts] = (1 - (1 - p)^m) / p (m when p = 0). The workload
    index is DoF x active control seconds per kept trajectory (DoF*s): how many joints the person steered, for how
    long, to obtain one demonstration. It uses the measured (unfatigued) active time; fatigue is reported beside it.
    """
    pool = _check_pool(attempts)
    _check_hours(session_h)
    dof = pool[0].dof
    p = float(np.mean([a.success for a in pool]))
    m = model.max_attempts
    p_kept = 1.0 - (1.0 - p) ** m
    attempts_per_started = p_kept / p if p > 0 else float(m)
    active_mean = float(np.mean([a.active_s for a in pool]))
    active_per_kept = active_mean * attempts_per_started / p_kept if p_kept > 0 else None
    return {
        "dof": dof,
        "success_rate": p,  # per attempt, from the pool
        "p_kept": p_kept,  # a started trajectory ends kept (within max_attempts)
        "attempts_per_kept_trajectory": attempts_per_started / p_kept if p_kept > 0 else None,
        "active_s_per_attempt": active_mean,
        "active_fraction": sum(a.active_s for a in pool) / sum(a.duration_s for a in pool),
        "active_s_per_trajectory": active_per_kept,  # None: the pool never succeeds
        "fatigue_end": fatigue_factor(model, session_h, dof),
        "workload_index": dof * active_per_kept if active_per_kept is not None else None,
        "workload_index_units": "DoF*s of active control per kept trajectory",
    }


def compare(
    shared: Sequence[Attempt], full: Sequence[Attempt], model: OperatorTimeModel, hours: float, seed: int
) -> dict:
    """Shared autonomy against full teleoperation: one session each for `hours`, both drawing from the same named
    seed stream (common random numbers, so the difference comes from the pools, not from the draw)."""
    _check_hours(hours)
    out: dict = {"source": SOURCE, "hours": float(hours), "seed": int(seed), "model": model.as_dict()}
    for name, pool in (("shared", shared), ("full", full)):
        session = simulate_session(pool, model, hours, named_rng(seed, SESSION_STREAM))
        out[name] = {**session, "workload": workload(pool, model, hours)}
    full_rate = out["full"]["trajectories_per_hour"]
    out["ratio_trajectories_per_hour"] = out["shared"]["trajectories_per_hour"] / full_rate if full_rate else None
    return out


def _check_pool(attempts: Sequence[Attempt]) -> list[Attempt]:
    pool = list(attempts)
    if not pool:
        raise WorkloadInputError("the attempt pool is empty: run a collection in simulation and pass its attempts")
    bad = [type(a).__name__ for a in pool if not isinstance(a, Attempt)]
    if bad:
        raise WorkloadInputError(f"the attempt pool must hold Attempt records, got {sorted(set(bad))}")
    dofs = sorted({int(a.dof) for a in pool})
    if len(dofs) > 1:  # one pool is one interface; mixing them would blur the DoF the fatigue depends on
        raise WorkloadInputError(f"the attempt pool mixes commanded DoF {dofs}: pass one interface's attempts per pool")
    return pool


def _check_hours(hours: float) -> None:
    if not (isinstance(hours, numbers.Real) and math.isfinite(hours) and hours > 0):
        raise WorkloadInputError(f"hours must be a finite number > 0, got {hours!r}")

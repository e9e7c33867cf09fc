"""The two policy slots: who commands the hand and who commands the arm, as a protocol and a registry each.

A `HandPolicy` turns the env's full observation dict (`DexEnv` keys: `hand_qpos`, `hand_effort`,
`tactile_raw`, `tactile_force`, `image_<camera>`, ...) into hand joint targets; an `ArmPolicy` turns
it into arm joint targets. Every experiment picks implementations by name from a registry, so
evaluation, the shared-autonomy copilot and rollouts never switch on a policy's type:

    policy = make_hand_policy("lstm", hand=env.hand, dt=env.dt, seed=3, checkpoint="models/lstm_hand/policy.pt")

Registry entries are "module:factory" strings, imported only when that name is built (so a rollout of
the force-adaptive controller does not load torch). A factory takes `(hand, dt, seed, **options)`:
`seed` seeds whatever the policy draws (a simulated operator's noise, a flow-matching sample).
Every policy built here is wrapped in the finite-value guard (pipeline/guard.py): an action with NaN,
Inf or the wrong shape is replaced by its last good one (or the env's current target) and counted.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from pipeline.errors import UnknownNameError
from pipeline.guard import CommandGuard
from pipeline.sim.hands.spec import HandSpec

Observation = Mapping[str, np.ndarray]


class HandPolicy(Protocol):
    """Drives the hand: `reset` at the start of each grasp, then one `act` per 30 Hz tick."""

    name: str

    def reset(self, seed: int | None = None) -> None:
        """Forget the episode so far. `seed` re-seeds the policy's own random stream (None: keep it)."""

    def act(self, obs: Observation) -> np.ndarray:
        """(n_act,) hand joint position targets (rad) for this tick."""


class ArmPolicy(Protocol):
    """Drives the arm: `reset` at episode start, then one `act` per 30 Hz tick."""

    name: str

    def reset(self, seed: int | None = None) -> None:
        """Forget the episode so far. `seed` re-seeds the policy's own random stream (None: keep it)."""

    def act(self, obs: Observation) -> np.ndarray:
        """(6,) arm joint position targets (rad), or (k, 6) spread evenly over the tick."""


HAND_POLICIES: dict[str, str] = {
    "force_adaptive": "pipeline.control.force_adaptive:make_policy",
    "hand_teleop": "pipeline.operators.hand_teleop:make_policy",
    "lstm": "pipeline.policies.lstm_hand:make_policy",
    "lerobot": "pipeline.policies.lerobot_slot:make_hand_policy",
}
ARM_POLICIES: dict[str, str] = {
    "replay": "pipeline.control.arm_replay:make_policy",
    "lerobot": "pipeline.policies.lerobot_slot:make_arm_policy",
}


class GuardedPolicy:
    """A policy whose every action passes the finite-value guard. Attributes of the wrapped policy
    (`done`, `policy`, ...) read through; `rejected` counts the actions that were replaced."""

    def __init__(self, policy: Any, width: int, hold_key: str, stream: bool = False) -> None:
        self.policy, self.width, self.hold_key, self.stream = policy, width, hold_key, stream
        self.guard = CommandGuard()

    @property
    def name(self) -> str:
        return self.policy.name

    @property
    def rejected(self) -> int:
        return sum(self.guard.rejected.values())

    def __getattr__(self, key: str) -> Any:
        return getattr(self.__dict__["policy"], key)

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)

    def act(self, obs: Observation) -> np.ndarray:
        out = self.policy.act(obs)
        shape = np.shape(out) if self.stream and len(np.shape(out)) == 2 else (self.width,)  # arm: (k, 6) streams too
        return self.guard(self.name, out, shape, hold=np.asarray(obs[self.hold_key], dtype=float))  # type: ignore[return-value]


def make_hand_policy(name: str, *, hand: HandSpec, dt: float, seed: int = 0, **options: Any) -> HandPolicy:
    """The hand policy registered as `name`, built for `hand` at control period `dt` (s), guarded."""
    policy = _factory(HAND_POLICIES, "hand policy", name)(hand=hand, dt=dt, seed=seed, **options)
    return GuardedPolicy(policy, hand.n_actuators, "hand_target")


def make_arm_policy(name: str, *, hand: HandSpec, dt: float, seed: int = 0, **options: Any) -> ArmPolicy:
    """The arm policy registered as `name` (`hand`: the hand on the arm, for policies that read it), guarded."""
    policy = _factory(ARM_POLICIES, "arm policy", name)(hand=hand, dt=dt, seed=seed, **options)
    return GuardedPolicy(policy, 6, "arm_target", stream=True)


def policy_module(registry: Mapping[str, str], name: str) -> str:
    """The module that implements registry entry `name` (its code is part of what the entry does)."""
    if name not in registry:
        raise UnknownNameError("policy", name, sorted(registry))
    return registry[name].split(":", 1)[0]


def _factory(registry: Mapping[str, str], kind: str, name: str) -> Callable[..., Any]:
    if name not in registry:
        raise UnknownNameError(kind, name, sorted(registry))
    module, attr = registry[name].split(":", 1)
    return getattr(importlib.import_module(module), attr)

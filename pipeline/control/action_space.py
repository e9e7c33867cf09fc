"""The arm's action spaces: what the first six action dims of an arm-hand policy mean, how a session's
recorded commands become them, and how a rollout turns them back into UR3e joint targets.

- `joint_abs`: the arm's joint position targets (rad), as the IK issued them. The hand of the policy
  must then also learn the arm's absolute configuration from the images (the early probe's space).
- `joint_delta`: joint targets relative to the measured joints, `q_target - q` (rad).
- `ee_delta`: how far the end-effector (hand base) target moves this tick, in the world frame:
  `[p_t - p_{t-1}, rotvec(R_t R_{t-1}^T)]` (m, rad) between the hand targets of consecutive ticks (the
  first tick's from the measured pose). A rollout moves its own target by it and drives the arm there
  through the same QP IK the VR operator drives (`ArmIK`), three solves a 30 Hz tick as the 90 Hz teleop
  loop does, so a policy fills the arm slot exactly as an operator does.

Why increments of the target, and not the target from the measured pose or from the arm's command:
the UR3e's servos trail a moving target by up to ~3 cm, and an offset from the measured pose folds
that lag into every label (such offsets replayed open loop placed 23 of 29 sessions, the increments
27); an offset from the command folds in the DART perturbation the command carries
(pipeline/teleop/noise.py), a label noise as large as the motion itself. On the same 100 shared-
autonomy sessions the privileged-state reference placed 30 of 40 with increments, 23 with offsets
from the measured pose and 4 with offsets from the command. A policy of increments must know how far
its command leads the arm: it reads `observation.ee_command_offset`. A replay adds the recorded
perturbation to the executed target (`ArmActuation.commands(perturbation=)`): part of the session,
not of its labels.

The space of a trained policy is written in its action names (`arm.<name>` in the dataset's `action`
feature, which DexVLA keeps as `action_feature_names`), so a checkpoint says what its actions mean:
`space_of` reads it back. Poses are (7,) [x, y, z, qw, qx, qy, qz].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from pipeline.control.ik import ArmIK
from pipeline.control.trajectory import apply_delta, pose_delta
from pipeline.errors import ConfigError, UnknownNameError
from pipeline.sim import ur3e_constants as UR

ACTION_SPACES = ("joint_abs", "joint_delta", "ee_delta")
EE_DELTA_NAMES = ("ee_dx", "ee_dy", "ee_dz", "ee_rx", "ee_ry", "ee_rz")
ARM_ACTION_NAMES: dict[str, tuple[str, ...]] = {
    "joint_abs": UR.JOINTS,
    "joint_delta": tuple(f"d_{j}" for j in UR.JOINTS),
    "ee_delta": EE_DELTA_NAMES,
}
ARM_ACTION_UNITS = {"joint_abs": "rad", "joint_delta": "rad", "ee_delta": "m (position), rad (rotation vector)"}
IK_SOLVES_PER_TICK = 3  # the teleop loop's 90 Hz input rate over the 30 Hz tick


def check_space(space: str) -> str:
    if space not in ACTION_SPACES:
        raise UnknownNameError("action space", space, ACTION_SPACES)
    return space


def space_of(arm_names: Sequence[str]) -> str:
    """The action space whose six arm action names are `arm_names` (bare, or with the `arm.` prefix)."""
    bare = tuple(n.removeprefix("arm.") for n in arm_names)
    for space, names in ARM_ACTION_NAMES.items():
        if bare == names:
            return space
    raise ConfigError(f"arm action names {list(arm_names)} belong to no action space; known: {ARM_ACTION_NAMES}")


# ---------------------------------------------------------------- datasets


def encode(space: str, arm_command: np.ndarray, arm_qpos: np.ndarray, ee_pose: np.ndarray, ee_target: np.ndarray) -> np.ndarray:
    """(T, 6) float32 arm actions of `space` from one episode's frames, in order: the joint targets issued
    (T, 6), the measured joints (T, 6), the measured hand pose (T, 7) and the hand target (T, 7)."""
    check_space(space)
    if space == "joint_abs":
        return np.asarray(arm_command, dtype=np.float32)
    if space == "joint_delta":
        return (np.asarray(arm_command, dtype=np.float64) - np.asarray(arm_qpos, dtype=np.float64)).astype(np.float32)
    if not len(ee_target):
        return np.zeros((0, 6), np.float32)
    before = np.concatenate([np.asarray(ee_pose[:1], dtype=np.float64), np.asarray(ee_target[:-1], dtype=np.float64)])
    return np.stack([pose_delta(p, t) for p, t in zip(before, np.asarray(ee_target, dtype=np.float64), strict=True)]).astype(np.float32)


# ---------------------------------------------------------------- rollouts


class ArmActuation:
    """Turns a policy's (6,) arm action of `space` into the tick's (k, 6) joint targets.

    ee_delta keeps its own hand target (from the measured hand pose at the first tick) and the IK's own
    joint state (as `OperatorArm` does, from the arm's target); `target` is the hand pose the last action
    moved it to (None for the joint spaces).
    """

    def __init__(self, space: str, hand: str, control_hz: float, solves: int = IK_SOLVES_PER_TICK) -> None:
        self.space = check_space(space)
        self.solves = solves
        self.ik = ArmIK(hand, 1.0 / (control_hz * solves)) if space == "ee_delta" else None
        self.q: np.ndarray | None = None
        self.target: np.ndarray | None = None

    def reset(self, arm_target: np.ndarray) -> None:
        self.q = np.asarray(arm_target, dtype=float).copy()
        self.target = None

    def commands(self, obs: Mapping[str, np.ndarray], action: np.ndarray, perturbation: np.ndarray | None = None) -> np.ndarray:
        """(k, 6) joint targets for `action`; `perturbation` (6,): an offset added to the executed hand
        target (a replay of a session collected with DART noise), never to `target`."""
        a = np.asarray(action, dtype=float).reshape(6)
        if self.space == "joint_abs":
            return a[None]
        if self.space == "joint_delta":
            return (np.asarray(obs["arm_qpos"], dtype=float) + a)[None]
        assert self.ik is not None
        if self.q is None:
            self.reset(obs["arm_target"])
        self.target = apply_delta(np.asarray(obs["ee_pose"], dtype=float) if self.target is None else self.target, a)
        end = self.target if perturbation is None else apply_delta(self.target, perturbation)  # where the arm is driven
        start = np.asarray(obs["ee_command"], dtype=float)  # where it is driven now
        move = pose_delta(start, end)
        out = []
        for j in range(1, self.solves + 1):  # the tick's move split over its input samples, as the operator's stream is
            self.q = self.ik.solve(self.q, apply_delta(start, move * (j / self.solves)))
            out.append(self.q.copy())
        return np.stack(out)


class SpaceArmPolicy:
    """An ArmPolicy from a policy whose `act` gives a (6,) arm action of `actuation.space` (the arm part
    of an arm-hand policy: `ArmView`): each tick's action becomes (k, 6) joint targets. An action with
    NaN or Inf holds the arm's target and is counted in `rejected`; `target` is the hand pose the last
    ee_delta action asked for (recorded as the frame's `command.ee_target`)."""

    def __init__(self, policy: object, actuation: ArmActuation) -> None:
        self.policy, self.actuation = policy, actuation
        self.name = getattr(policy, "name", "policy")
        self.rejected = 0

    @property
    def target(self) -> np.ndarray | None:
        return self.actuation.target

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)  # type: ignore[attr-defined]
        self.actuation.q = None
        self.actuation.target = None

    def reads_observation(self) -> bool:
        return bool(getattr(self.policy, "reads_observation", lambda: True)())

    def act(self, obs: dict) -> np.ndarray:
        a = np.asarray(self.policy.act(obs), dtype=float)  # type: ignore[attr-defined]
        if a.shape != (6,) or not np.isfinite(a).all():
            self.rejected += 1
            self.actuation.target = None
            return np.asarray(obs["arm_target"], dtype=float)[None]
        return self.actuation.commands(obs, a)

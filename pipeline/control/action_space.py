"""The arm's action spaces: what the first six action dims of an arm-hand policy mean, how a session's
recorded commands become them, and how a rollout turns them back into UR3e joint targets.

- `joint_abs`: the arm's joint position targets (rad), as the IK issued them. The hand of the policy
  must then also learn the arm's absolute configuration from the images (the early probe's space).
- `joint_delta`: joint targets relative to the measured joints, `q_target - q` (rad).
- `ee_delta`: the end-effector (hand base) target relative to where the arm is commanded now, in the
  world frame: `[p_target - p_c, rotvec(R_target R_c^T)]` (m, rad), where `c` is the pose the arm's
  current joint targets give (the env's `ee_command`, forward kinematics). A rollout adds it to that
  pose and drives the arm there through the same QP IK the VR operator drives (`ArmIK`), three solves
  a 30 Hz tick as the 90 Hz teleop loop does, so a policy fills the arm slot as an operator does.

Why relative to the command, not to the measured pose: the UR3e's servos trail a moving target by up
to ~3 cm, and an offset from the measured pose folds that lag into the label, so any change of the lag
shifts every later target for good (such offsets, replayed open loop, placed 23 of 29 sessions). The
command is where the arm is sent, whatever its tracking does; a policy that needs the lag reads it
(`observation.ee_command_offset`). And why not increments of the operator's own path: under DART noise
(pipeline/teleop/noise.py) the command is knocked off that path, and a label taken from the perturbed
command points back to it, which is the correction the noise is there to teach. A replay adds the
recorded perturbation back (`ArmActuation.commands(perturbation=)`), so it drives the arm as recorded.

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


def encode(
    space: str, arm_command: np.ndarray, arm_qpos: np.ndarray, ee_pose: np.ndarray, ee_target: np.ndarray, ee_command_offset: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """(T, 6) float32 arm actions of `space` from a session's frames: the joint targets issued (T, 6), the
    measured joints (T, 6), the measured hand pose (T, 7), the commanded hand target (T, 7) and the
    commanded pose's offset from the measured one (T, 6: `observation.ee_command_offset`)."""
    check_space(space)
    if space == "joint_abs":
        return np.asarray(arm_command, dtype=np.float32)
    if space == "joint_delta":
        return (np.asarray(arm_command, dtype=np.float64) - np.asarray(arm_qpos, dtype=np.float64)).astype(np.float32)
    if not len(ee_target):
        return np.zeros((0, 6), np.float32)
    pose, target, offset = (np.asarray(x, dtype=np.float64) for x in (ee_pose, ee_target, ee_command_offset))
    return np.stack([pose_delta(apply_delta(p, o), t) for p, t, o in zip(pose, target, offset, strict=True)]).astype(np.float32)


# ---------------------------------------------------------------- rollouts


class ArmActuation:
    """Turns a policy's (6,) arm action of `space` into the tick's (k, 6) joint targets.

    ee_delta keeps the IK's own joint state (as `OperatorArm` does, from the arm's target at the first
    tick); `target` is the hand pose the last action asked for (None for the joint spaces).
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
        start = np.asarray(obs["ee_command"], dtype=float)
        self.target = apply_delta(start, a)
        end = self.target if perturbation is None else apply_delta(self.target, perturbation)  # where the arm is driven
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

"""What one embodiment records: its dataset schemas, and the frame a tick's observation and actions become.

The same functions build the frames a collection stages and the observation a policy reads in
closed loop (`observation_features`), so training data and rollouts can never disagree on a key.
`obs` is a `DexEnv` observation (`hand_qpos`, `hand_effort`, `tactile_raw`, `tactile_force`,
`tactile_slip`, `arm_qpos` and `ee_command` in arm mode, `image_<camera>` when rendered).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from pipeline.data.schema import (
    ACTION,
    ARM_SOURCE,
    EE_PERTURBATION,
    EE_TARGET,
    HAND_SOURCE,
    INTERVENTION,
    OBS_EE_COMMAND_OFFSET,
    OBS_EE_POSE,
    OBS_EFFORT,
    OBS_STATE,
    OBS_TACTILE_FORCE,
    OBS_TACTILE_RAW,
    OBS_TACTILE_SLIP,
    PRIV_OBJECT_POSE,
    PRIV_TARGET_REGION,
    DatasetSchema,
    Source,
    arm_hand_schema,
    hand_demos_schema,
    hand_vla_demos_schema,
    image_key,
)
from pipeline.control.trajectory import pose_delta
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.ur3e_constants import JOINTS as ARM_JOINTS

Observation = Mapping[str, np.ndarray]


def hand_demos_schema_for(hand: HandSpec) -> DatasetSchema:
    """`hand_demos_schema` for a hand model of pipeline/sim/hands (e.g. `hand_spec("xhand")`)."""
    return hand_demos_schema([a.joint for a in hand.actuators], hand.finger_names, (hand.pad.rows, hand.pad.cols))


def hand_vla_demos_schema_for(hand: HandSpec, camera: str, image_hw: tuple[int, int]) -> DatasetSchema:
    """`hand_vla_demos_schema` for a hand model of pipeline/sim/hands and its wrist camera `camera`."""
    return hand_vla_demos_schema([a.joint for a in hand.actuators], hand.finger_names, camera, image_hw, (hand.pad.rows, hand.pad.cols))


def arm_hand_schema_for(hand: HandSpec, cameras: Sequence[str], image_hw: tuple[int, int], video: bool = True) -> DatasetSchema:
    """`arm_hand_schema` for the UR3e and a hand model of pipeline/sim/hands."""
    return arm_hand_schema(
        ARM_JOINTS, [a.joint for a in hand.actuators], hand.finger_names, cameras, image_hw, (hand.pad.rows, hand.pad.cols), video
    )


def observation_features(obs: Observation, arm: bool, cameras: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The `observation.*` features of one tick: state is [arm | hand] joints with `arm` (and the hand's
    pose, `observation.ee_pose`), else the hand's joints."""
    state = np.concatenate([obs["arm_qpos"], obs["hand_qpos"]]) if arm else obs["hand_qpos"]
    out = {
        OBS_STATE: np.asarray(state, dtype=np.float32),
        **({OBS_EE_POSE: np.asarray(obs["ee_pose"], dtype=np.float32), OBS_EE_COMMAND_OFFSET: command_offset(obs["ee_pose"], obs["ee_command"])} if arm else {}),
        OBS_EFFORT: np.asarray(obs["hand_effort"], dtype=np.float32),
        OBS_TACTILE_RAW: obs["tactile_raw"],
        OBS_TACTILE_FORCE: obs["tactile_force"],
        OBS_TACTILE_SLIP: obs["tactile_slip"],
    }
    for cam in cameras:
        out[image_key(cam)] = obs[f"image_{cam}"]
    return out


def command_offset(ee_pose: np.ndarray, ee_command: np.ndarray) -> np.ndarray:
    """(6,) float32 `observation.ee_command_offset`: the commanded hand pose from the measured one."""
    return pose_delta(np.asarray(ee_pose, dtype=np.float64), np.asarray(ee_command, dtype=np.float64)).astype(np.float32)


def _code(value: int | bool) -> np.ndarray:
    return np.array([int(value)], dtype=np.int64)


def hand_frame(obs: Observation, action: np.ndarray, hand_source: Source, cameras: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """One frame of the `hand_demos` schema (with `cameras`: of `hand_vla_demos`): the hand's
    observation, its action and who produced it."""
    return {
        HAND_SOURCE: _code(hand_source),
        **observation_features(obs, arm=False, cameras=cameras),
        ACTION: np.asarray(action, dtype=np.float32),
    }


def arm_hand_frame(
    obs: Observation, arm: np.ndarray, hand: np.ndarray, arm_source: Source, hand_source: Source, intervention: bool,
    cameras: Sequence[str], ee_target: np.ndarray | None = None, target_region: Sequence[float] | None = None,
    perturbation: np.ndarray | None = None,
) -> dict[str, np.ndarray]:  # fmt: skip
    """One 30 Hz frame of the `arm_hand` schema from an observation and the actions issued at it.
    ee_target: the hand pose the arm was driven toward (None: none, the measured pose stands in);
    target_region: the scene's (x, y, half-size), zeros for a scene without one; perturbation: the DART
    offset of the executed target (None: zeros)."""
    return {
        **observation_features(obs, arm=True, cameras=cameras),
        ACTION: np.concatenate([arm, hand]).astype(np.float32),
        EE_TARGET: np.asarray(obs["ee_pose"] if ee_target is None else ee_target, dtype=np.float32),
        EE_PERTURBATION: np.zeros(6, np.float32) if perturbation is None else np.asarray(perturbation, dtype=np.float32),
        PRIV_OBJECT_POSE: np.asarray(obs["object_pose"], dtype=np.float32),
        PRIV_TARGET_REGION: np.zeros(3, np.float32) if target_region is None else np.asarray(target_region, dtype=np.float32),
        ARM_SOURCE: _code(arm_source),
        HAND_SOURCE: _code(hand_source),
        INTERVENTION: _code(intervention),
    }


def stack_frames(rows: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Per-tick frames -> one episode's `(T, *shape)` arrays keyed by feature ({} for no frames)."""
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]} if rows else {}

"""The LeRobot feature schemas of the project's datasets, versioned, declared in one place.

A schema is built from feature builders (joint vectors, tactile, cameras, provenance) parameterised
by the hand's joint names and taxel layout, so another hand or a new dataset is one more function.
`DatasetSchema.lerobot_features()` is what `LeRobotDataset.create(features=...)` takes.

Provenance: every frame records which source produced its arm and hand actions as int64 codes of
`Source` (`provenance.arm_source`, `provenance.hand_source`) and whether the operator had taken
over from a policy (`provenance.intervention`). It is deliberately not under `action.`: LeRobot's
`dataset_to_policy_features` turns every key starting with `action` into a policy output, and
every key starting with `observation` into a policy input, so provenance lives under its own prefix.

This module is layer 0 (pipeline/layers.py): feature keys are spelled here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from pipeline.errors import DatasetError

# Bump when a feature of any schema below changes (key, dtype, shape, names, unit or meaning).
# 2: arm_hand gained observation.ee_pose, observation.ee_command_offset, command.ee_target,
#    command.ee_perturbation and privileged.{object_pose,target_region}.
SCHEMA_VERSION = 2
HAND_DEMOS = "hand_demos"
HAND_VLA_DEMOS = "hand_vla_demos"
ARM_HAND = "arm_hand"

HAND_PREFIX = "hand."
ARM_PREFIX = "arm."
OBS_STATE = "observation.state"
OBS_EFFORT = "observation.effort"
OBS_TACTILE_RAW = "observation.tactile.raw"
OBS_TACTILE_FORCE = "observation.tactile.force"
OBS_TACTILE_SLIP = "observation.tactile.slip"
OBS_TACTILE_LATENT = "observation.tactile.latent"  # (tips, 128) autoencoder latents f^{tac-s} (models/tactile_ae)
OBS_IMAGES_PREFIX = "observation.images."
OBS_EE_POSE = "observation.ee_pose"  # (7,) measured hand base pose in the world [x, y, z, qw, qx, qy, qz]
OBS_EE_COMMAND_OFFSET = "observation.ee_command_offset"  # (6,) the pose the arm's joint targets give, from the measured one
ACTION = "action"
EE_TARGET = "command.ee_target"  # (7,) the hand pose the arm was commanded toward at this frame (the IK's target)
EE_PERTURBATION = "command.ee_perturbation"  # (6,) the DART offset the executed target had on top of it (zeros: none)
PRIVILEGED_PREFIX = "privileged."  # simulator state no real robot records: references and analysis only, never a policy input
PRIV_OBJECT_POSE = PRIVILEGED_PREFIX + "object_pose"
PRIV_TARGET_REGION = PRIVILEGED_PREFIX + "target_region"
POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")
PROVENANCE_PREFIX = "provenance."
HAND_SOURCE = PROVENANCE_PREFIX + "hand_source"
ARM_SOURCE = PROVENANCE_PREFIX + "arm_source"
INTERVENTION = PROVENANCE_PREFIX + "intervention"
# LeRobot fills these itself (add_frame / save_episode); a schema may not declare them.
LEROBOT_RESERVED = ("task", "timestamp", "frame_index", "episode_index", "index", "task_index")
TAXEL_COMPONENTS = ("normal", "shear_1", "shear_2")  # taxel frame; shear_1 runs proximal -> distal
TIP_AXES = ("x", "y", "z")  # fingertip body frame
# The largest magnitude a recorded value of each unit can have in a healthy episode: far above what a
# grasp produces (joints stay within one turn, fingertips see tens of newtons), far below a blow-up.
MAX_ABS_BY_UNIT = {"rad": 7.0, "N m": 100.0, "N": 1000.0, "m/s": 50.0}


class FrameValueError(DatasetError):
    """A frame holds a value no healthy episode records: NaN, Inf, out of range, or an unknown code."""


class Source(IntEnum):
    """Who produced an action. Stored per frame as its int code; names are lower case in metadata."""

    CONTROLLER = 0  # the force-adaptive grasp controller (scripted, parameterised)
    TELEOP = 1  # hand teleoperation (in simulation: a simulated operator model)
    POLICY = 2  # an autonomous learned policy (LSTM, DexGrasp-VLA, pi_uni) in rollout
    COPILOT = 3  # the hand copilot driving the hand under shared autonomy
    OPERATOR = 4  # the operator driving the arm, or taking over during a recovery

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def parse(cls, value: str | int | Source) -> Source:
        """`"teleop"`, `1` or `Source.TELEOP` -> `Source.TELEOP`; anything else is a DatasetError."""
        try:
            if isinstance(value, str):
                return cls[value.upper()]
            return cls(int(value))
        except (KeyError, ValueError):
            known = ", ".join(f"{s.label} ({s.value})" for s in cls)
            raise DatasetError(f"unknown action source {value!r}; known sources: {known}") from None


@dataclass(frozen=True)
class FeatureSpec:
    """One LeRobot feature plus the unit and meaning LeRobot has no field for (shown in the card)."""

    key: str
    dtype: str  # a numpy dtype name, or LeRobot's "image" / "video"
    shape: tuple[int, ...]
    names: tuple[str, ...] | None  # per-element names (1-D) or per-axis names (N-D, as for images)
    unit: str
    description: str

    @property
    def is_visual(self) -> bool:
        return self.dtype in ("image", "video")

    def lerobot(self) -> dict:
        return {"dtype": self.dtype, "shape": self.shape, "names": None if self.names is None else list(self.names)}


@dataclass(frozen=True)
class DatasetSchema:
    """A named, versioned set of features; the order is the column order of the dataset."""

    name: str
    version: int
    features: tuple[FeatureSpec, ...]

    def __post_init__(self) -> None:
        keys = [f.key for f in self.features]
        dupes = sorted({k for k in keys if keys.count(k) > 1})
        if dupes:
            raise DatasetError(f"schema {self.name}: duplicate feature keys {dupes}")
        bad = [k for k in keys if "/" in k or k in LEROBOT_RESERVED]
        if bad:
            raise DatasetError(f"schema {self.name}: feature keys {bad} are LeRobot's own or contain '/'")

    @property
    def id(self) -> str:
        return f"{self.name} v{self.version}"

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(f.key for f in self.features)

    @property
    def has_videos(self) -> bool:
        return any(f.dtype == "video" for f in self.features)

    def __getitem__(self, key: str) -> FeatureSpec:
        for f in self.features:
            if f.key == key:
                return f
        raise DatasetError(f"schema {self.id} has no feature {key!r}; features: {', '.join(self.keys)}")

    def lerobot_features(self) -> dict[str, dict]:
        """The `features` argument of `LeRobotDataset.create` (fresh dicts, safe to mutate)."""
        return {f.key: f.lerobot() for f in self.features}

    def check_frames(self, frames: Mapping[str, np.ndarray], where: str) -> dict[str, np.ndarray]:
        """Check one episode's per-frame arrays `(T, *shape)` against the schema; return them normalised.

        A shape-(1,) feature may be given as `(T,)`; it comes back as `(T, 1)`. Raises DatasetError
        naming `where` (e.g. the episode) and the feature on a missing/extra key, a wrong dtype or
        shape, or arrays of different lengths; FrameValueError (naming the frames) on NaN or Inf, a
        magnitude beyond MAX_ABS_BY_UNIT for the feature's unit, or a provenance code that is not a
        `Source` (or a flag that is not 0/1).
        """
        missing = [k for k in self.keys if k not in frames]
        extra = sorted(set(frames) - set(self.keys))
        if missing or extra:
            raise DatasetError(f"{where}: frames do not match schema {self.id}: missing {missing}, unexpected {extra}")
        out: dict[str, np.ndarray] = {}
        lengths: dict[str, int] = {}
        for f in self.features:
            a = np.asarray(frames[f.key])
            if f.shape == (1,) and a.ndim == 1:
                a = a[:, None]
            expected_dtype = np.dtype("uint8") if f.is_visual else np.dtype(f.dtype)
            if a.dtype != expected_dtype:
                raise DatasetError(
                    f"{where}: feature '{f.key}' has dtype {a.dtype}, schema {self.id} expects {expected_dtype}"
                )
            if a.ndim < 1 or tuple(a.shape[1:]) != f.shape:
                raise DatasetError(
                    f"{where}: feature '{f.key}' has per-frame shape {tuple(a.shape[1:])}, "
                    f"schema {self.id} expects {f.shape} (arrays are (T, *shape))"
                )
            lengths[f.key] = a.shape[0]
            out[f.key] = a
        if len(set(lengths.values())) != 1 or 0 in lengths.values():
            raise DatasetError(f"{where}: every feature needs the same number of frames (>= 1), got {lengths}")
        for f in self.features:
            _check_values(where, f, out[f.key])
        return out


def _check_values(where: str, f: FeatureSpec, a: np.ndarray) -> None:
    if f.is_visual:
        return
    flat = a.reshape(len(a), -1)
    if np.issubdtype(a.dtype, np.floating):
        bad = ~np.isfinite(flat).all(axis=1)
        if bad.any():
            frames = np.flatnonzero(bad)
            raise FrameValueError(f"{where}: feature '{f.key}' has NaN/Inf at frames {frames[:10].tolist()} ({frames.size} frames)")
        limit = MAX_ABS_BY_UNIT.get(f.unit)
        if limit is not None and (over := np.abs(flat).max(axis=1) > limit).any():
            i = int(np.flatnonzero(over)[0])
            raise FrameValueError(
                f"{where}: feature '{f.key}' reaches {float(np.abs(flat[i]).max()):.4g} {f.unit} at frame {i}, beyond the "
                f"{limit:g} {f.unit} no healthy episode exceeds ({int(over.sum())} frames)"
            )
    elif f.unit in ("enum", "flag"):
        allowed = {s.value for s in Source} if f.unit == "enum" else {0, 1}
        unknown = sorted(set(np.unique(flat).tolist()) - allowed)
        if unknown:
            raise FrameValueError(f"{where}: feature '{f.key}' has codes {unknown[:10]}; allowed: {sorted(allowed)}")


# ---------------------------------------------------------------- feature builders


def joint_vector(key: str, joints: Sequence[str], prefix: str, unit: str, description: str) -> FeatureSpec:
    """A (n_joints,) float32 vector whose element names are `<prefix><joint>`."""
    for j in joints:
        if "." in j or "/" in j:
            raise DatasetError(f"{key}: joint name {j!r} must be bare (the schema adds the {prefix!r} prefix)")
    names = tuple(prefix + j for j in joints)
    return FeatureSpec(key, "float32", (len(names),), names, unit, f"{description} [{', '.join(names)}]")


def tactile_features(fingers: Sequence[str], rows: int, cols: int) -> tuple[FeatureSpec, ...]:
    """Raw taxels (n_tips, rows, cols, 3), resultants (n_tips, 3) and slip (n_tips,) per fingertip."""
    n = len(fingers)
    tips = ", ".join(fingers)
    return (
        FeatureSpec(
            OBS_TACTILE_RAW, "float32", (n, rows, cols, 3), ("finger", "row", "col", "component"), "N",
            f"tri-axial taxel forces per fingertip ({tips}), rows proximal->distal, in the taxel frame "
            f"[{', '.join(TAXEL_COMPONENTS)}]",
        ),
        FeatureSpec(
            OBS_TACTILE_FORCE, "float32", (n, 3), ("finger", "axis"), "N",
            f"resultant force per fingertip ({tips}) in the fingertip frame [{', '.join(TIP_AXES)}]",
        ),
        FeatureSpec(
            OBS_TACTILE_SLIP, "float32", (n,), tuple(fingers), "m/s",
            f"force-weighted tangential slip speed per fingertip ({tips})",
        ),
    )  # fmt: skip


def image_key(camera: str) -> str:
    """`wrist` -> `observation.images.wrist`."""
    return OBS_IMAGES_PREFIX + camera


def tactile_latent_feature(fingers: Sequence[str], latent_dim: int) -> FeatureSpec:
    """`observation.tactile.latent`: (n_tips, latent_dim) float32, the tactile autoencoder's f^{tac-s}."""
    return FeatureSpec(
        OBS_TACTILE_LATENT, "float32", (len(fingers), latent_dim), ("finger", "latent"), "1",
        f"spatial tactile latent per fingertip ({', '.join(fingers)}) from the tactile autoencoder",
    )  # fmt: skip


def camera_feature(camera: str, height: int, width: int, video: bool = True) -> FeatureSpec:
    """An RGB camera `observation.images.<camera>`: (H, W, 3) uint8, stored as video or PNG images."""
    return FeatureSpec(
        image_key(camera), "video" if video else "image", (height, width, 3),
        ("height", "width", "channels"), "rgb", f"camera '{camera}' RGB image",
    )  # fmt: skip


def pose_feature(key: str, description: str) -> FeatureSpec:
    """A (7,) float32 pose [x, y, z, qw, qx, qy, qz] in the world frame (m, unit quaternion)."""
    return FeatureSpec(key, "float32", (7,), POSE_NAMES, "m, quaternion", f"{description} [{', '.join(POSE_NAMES)}]")


def source_feature(part: str) -> FeatureSpec:
    """`provenance.<part>_source`: (1,) int64 `Source` code of who produced this frame's `part` action."""
    codes = ", ".join(f"{s.value}={s.label}" for s in Source)
    return FeatureSpec(
        f"{PROVENANCE_PREFIX}{part}_source", "int64", (1,), None, "enum", f"source of the {part} action ({codes})"
    )


def intervention_feature() -> FeatureSpec:
    """`provenance.intervention`: (1,) int64, 1 where the operator has taken over from a policy."""
    return FeatureSpec(INTERVENTION, "int64", (1,), None, "flag", "1 if the operator intervened at this frame, else 0")


# ---------------------------------------------------------------- dataset schemas


def hand_demos_schema(
    joints: Sequence[str], fingers: Sequence[str], taxel_grid: tuple[int, int] = (10, 12)
) -> DatasetSchema:
    """The `hand_demos` dataset: handheld grasps by the force-adaptive controller and hand teleop.

    joints: the hand's actuated joints in actuator order, bare names (`thumb_rot`, ...); fingers: the
    tactile fingertips in order; taxel_grid: (rows, cols) of each fingertip pad. For Xhand this is
    state/effort/action (12,), raw tactile (5, 10, 12, 3), force (5, 3), slip (5,).
    """
    return DatasetSchema(
        name=HAND_DEMOS,
        version=SCHEMA_VERSION,
        features=(
            joint_vector(OBS_STATE, joints, HAND_PREFIX, "rad", "hand joint positions"),
            joint_vector(OBS_EFFORT, joints, HAND_PREFIX, "N m", "hand actuator efforts"),
            *tactile_features(fingers, *taxel_grid),
            joint_vector(ACTION, joints, HAND_PREFIX, "rad", "hand joint position targets"),
            source_feature("hand"),
        ),
    )


def hand_vla_demos_schema(
    joints: Sequence[str], fingers: Sequence[str], camera: str, image_hw: tuple[int, int], taxel_grid: tuple[int, int] = (10, 12)
) -> DatasetSchema:
    """The `hand_vla_demos` dataset: the LSTM expert's handheld grasps in clutter, approach included.

    The `hand_demos` features plus the eye-in-hand camera `camera` (video, (H, W, 3) uint8) the
    hand VLA sees; the language instruction is LeRobot's per-frame `task` ("grasp the red mug").
    Approach frames hold the open pose (`provenance.hand_source` = controller); the expert's frames
    after the pre-grasp are `policy`.
    """
    base = hand_demos_schema(joints, fingers, taxel_grid)
    return DatasetSchema(name=HAND_VLA_DEMOS, version=SCHEMA_VERSION, features=(*base.features, camera_feature(camera, *image_hw)))


def arm_hand_schema(
    arm_joints: Sequence[str], hand_joints: Sequence[str], fingers: Sequence[str], cameras: Sequence[str],
    image_hw: tuple[int, int], taxel_grid: tuple[int, int] = (10, 12), video: bool = True,
) -> DatasetSchema:
    """The arm-hand datasets (shared autonomy, full teleoperation, policy rollouts, corrections).

    observation.state and action are [arm (6) | hand (n)] joint positions / targets with names
    `arm.<joint>` and `hand.<joint>` (the VLA's Arm-Hand Feature Enhancement splits on them); images
    come from every camera; provenance says who commanded the arm and the hand at each frame.
    The action of frame t is the command issued at t (never a later one); `command.ee_target` is the
    hand pose the arm was driven toward then, so the arm's action in another space
    (pipeline/control/action_space.py: ee_delta) is computed from the frame itself. `privileged.*` is
    the simulator's object pose and target region: for privileged-state references and analysis.
    """
    for j in (*arm_joints, *hand_joints):
        if "." in j or "/" in j:
            raise DatasetError(f"arm_hand schema: joint name {j!r} must be bare (the schema adds arm./hand.)")
    names = tuple(ARM_PREFIX + j for j in arm_joints) + tuple(HAND_PREFIX + j for j in hand_joints)
    listed = ", ".join(names)
    return DatasetSchema(
        name=ARM_HAND,
        version=SCHEMA_VERSION,
        features=(
            FeatureSpec(OBS_STATE, "float32", (len(names),), names, "rad", f"arm and hand joint positions [{listed}]"),
            pose_feature(OBS_EE_POSE, "measured hand base (wrist) pose in the world"),
            FeatureSpec(OBS_EE_COMMAND_OFFSET, "float32", (6,), ("dx", "dy", "dz", "rx", "ry", "rz"), "m, rad",
                        "where the arm's joint targets put the hand base, from its measured pose (world frame, rotation "
                        "vector): the servo lag of a moving arm"),  # fmt: skip
            joint_vector(OBS_EFFORT, hand_joints, HAND_PREFIX, "N m", "hand actuator efforts"),
            *tactile_features(fingers, *taxel_grid),
            *(camera_feature(c, *image_hw, video=video) for c in cameras),
            FeatureSpec(ACTION, "float32", (len(names),), names, "rad", f"arm and hand joint position targets [{listed}]"),
            pose_feature(EE_TARGET, "the hand base pose the arm was driven toward at this frame (the operator's or policy's target; the measured pose when none)"),
            FeatureSpec(EE_PERTURBATION, "float32", (6,), ("dx", "dy", "dz", "rx", "ry", "rz"), "m, rad",
                        "DART noise: the offset of the executed target from command.ee_target (world frame, rotation vector; zeros: none)"),  # fmt: skip
            pose_feature(PRIV_OBJECT_POSE, "the target object's pose (simulator state, never a policy input)"),
            FeatureSpec(PRIV_TARGET_REGION, "float32", (3,), ("x", "y", "half_size"), "m",
                        "the target region's centre and half size (simulator state, never a policy input)"),  # fmt: skip
            source_feature("arm"),
            source_feature("hand"),
            intervention_feature(),
        ),
    )

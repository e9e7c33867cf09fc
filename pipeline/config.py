"""Typed, frozen views of params.yaml: one dataclass per section, strict loading.

A missing key, an unknown key or a value of the wrong type is an error that names the file, the
key and the expected type; nothing falls back to a silent default. Defaults in the dataclasses
exist for building configs in code and tests; the params file must still list every key.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import yaml

from pipeline.errors import ConfigError
from pipeline.teleop.workload import OperatorTimeModel
from pipeline.policies.hand_configs import DERIVED, LSTMHandConfig, LSTMHandTrainConfig, TactileAEConfig, TactileAETrainConfig

T = TypeVar("T")

DEFAULT_PARAMS = Path("params.yaml")


# ---------------------------------------------------------------- sections


@dataclass(frozen=True)
class SimConfig:
    """The simulated world: timing, rendering and sensing switches."""

    control_hz: float = 30.0  # control and recording rate (the paper's 30 Hz)
    substeps: int = 16  # physics steps per control tick; timestep = 1 / (control_hz * substeps)
    image_height: int = 96
    image_width: int = 128
    cameras: tuple[str, ...] = ("scene_left", "scene_right", "wrist")
    render: bool = False  # render camera images into observations
    tactile: bool = True  # compute the (5, 10, 12, 3) taxel map each tick
    shadows: bool = False
    hand: str = "xhand"  # which hand model (see pipeline/sim/hands)

    def __post_init__(self) -> None:
        _check(self.control_hz > 0, "sim.control_hz", "must be > 0", self.control_hz)
        _check(self.substeps >= 1, "sim.substeps", "must be >= 1", self.substeps)
        _check(self.image_height >= 16, "sim.image_height", "must be >= 16", self.image_height)
        _check(self.image_width >= 16, "sim.image_width", "must be >= 16", self.image_width)

    @property
    def timestep(self) -> float:
        return 1.0 / (self.control_hz * self.substeps)


@dataclass(frozen=True)
class ObjectsConfig:
    """The procedural object catalog and its splits."""

    n_hand_train: int = 60
    n_arm_train: int = 20
    n_unseen: int = 30
    size_range_m: tuple[float, float] = (0.03, 0.12)  # largest dimension
    mass_range_kg: tuple[float, float] = (0.02, 0.5)
    friction_range: tuple[float, float] = (0.4, 1.2)

    def __post_init__(self) -> None:
        for key in ("n_hand_train", "n_arm_train", "n_unseen"):
            _check(getattr(self, key) >= 1, f"objects.{key}", "must be >= 1", getattr(self, key))
        for key in ("size_range_m", "mass_range_kg", "friction_range"):
            lo, hi = getattr(self, key)
            _check(0 < lo < hi, f"objects.{key}", "must be [low, high] with 0 < low < high", (lo, hi))


@dataclass(frozen=True)
class GraspCheckConfig:
    """The scripted handheld grasp check run over the whole catalog."""

    lift_m: float = 0.10
    hold_s: float = 2.0
    close_s: float = 1.0
    held_min_lift_m: float = 0.08  # object must end at least this far above where it started
    max_objects: int = 0  # 0 = every object in the catalog
    workers: int = 0  # 0 = one per core


Range = tuple[float, float]


@dataclass(frozen=True)
class HandDemosConfig:
    """The `hand_demos` collection: force-adaptive controller and simulated hand-teleop demos.

    Every range is [low, high] and is sampled uniformly per episode from the project seed.
    """

    n_controller: int = 68  # the paper's 68 parameterised force-adaptive demonstrations
    n_teleop: int = 150  # the paper's 150 hand-teleoperation demonstrations
    split: str = "hand_train"
    workers: int = 0  # 0 = one per core
    # force-adaptive controller q_c = q_m + q0 exp(-k f_z) (pipeline/control/force_adaptive.py)
    controller_q0: Range = (0.6, 1.1)
    controller_k: Range = (0.02, 0.08)
    controller_finger_scale: Range = (0.85, 1.15)
    controller_thumb_lag_s: Range = (0.0, 0.3)
    # simulated hand teleoperation (pipeline/teleop/hand_teleop.py)
    teleop_reaction_delay_s: Range = (0.1, 0.4)
    teleop_close_s: Range = (0.4, 1.0)
    teleop_closure: Range = (0.55, 1.0)
    teleop_finger_variation: Range = (-0.15, 0.1)
    teleop_thumb_lag_s: Range = (0.0, 0.25)
    teleop_tracking_noise_rad: Range = (0.005, 0.03)
    teleop_tremor_rad: Range = (0.0, 0.03)
    teleop_tremor_hz: Range = (4.0, 10.0)
    # simulated handheld operator (pipeline/teleop/handheld_operator.py)
    operator_approach_s: Range = (0.8, 1.6)
    operator_approach_tilt_deg: Range = (0.0, 45.0)
    operator_grasp_wait_s: Range = (0.8, 1.5)
    operator_reaction_delay_s: Range = (0.15, 0.4)
    operator_position_error_m: Range = (-0.006, 0.006)
    operator_tremor_m: Range = (0.0005, 0.002)
    operator_tremor_hz: Range = (6.0, 11.0)

    def __post_init__(self) -> None:
        _check(self.n_controller >= 0 and self.n_teleop >= 0, "hand_demos.n_controller/n_teleop", "must be >= 0", (self.n_controller, self.n_teleop))
        _check_ranges(self, "hand_demos")

    def ranges(self, prefix: str) -> dict[str, Range]:
        """The ranges of one group ('controller', 'teleop', 'operator') without the prefix."""
        return _group(self, prefix)


@dataclass(frozen=True)
class TactileAEStageConfig:
    """The `tactile_ae` stage: the fingertip autoencoder (model size and training)."""

    model: TactileAEConfig = field(default_factory=TactileAEConfig)
    train: TactileAETrainConfig = field(default_factory=TactileAETrainConfig)


@dataclass(frozen=True)
class LSTMHandStageConfig:
    """The `lstm_hand` stage: the vision-free LSTM hand policy trained by behaviour cloning."""

    episodes: Literal["successful", "all"] = "successful"  # which hand_demos episodes to imitate
    model: LSTMHandConfig = field(default_factory=LSTMHandConfig)
    train: LSTMHandTrainConfig = field(default_factory=LSTMHandTrainConfig)


@dataclass(frozen=True)
class LSTMHandEvalConfig:
    """The `lstm_hand_eval` stage: closed-loop handheld grasps, same trials for every controller."""

    trials_per_split: int = 50
    splits: tuple[str, ...] = ("hand_train", "unseen")
    workers: int = 0

    def __post_init__(self) -> None:
        _check(self.trials_per_split >= 1, "lstm_hand_eval.trials_per_split", "must be >= 1", self.trials_per_split)


@dataclass(frozen=True)
class TeleopConfig:
    """The teleop stack (pipeline/teleop): mapping limits and the live pose endpoint. The input rate
    is the paper's 90 Hz (`pipeline.teleop.messages.VR_RATE_HZ`), recording the sim's 30 Hz."""

    workspace_lo: tuple[float, float, float] = (-0.20, -0.30, 0.02)  # m, world box the hand target stays in
    workspace_hi: tuple[float, float, float] = (0.30, 0.30, 0.45)
    max_speed_m_s: float = 0.5  # end-effector translation speed limit
    max_angular_speed_rad_s: float = 2.0
    stale_s: float = 0.1  # watchdog: a live stream older than this holds the arm
    port: int = 9870  # UDP port of the live endpoint (localhost)

    def __post_init__(self) -> None:
        _check(all(lo < hi for lo, hi in zip(self.workspace_lo, self.workspace_hi)), "teleop.workspace_lo/hi", "must have lo < hi per axis", (self.workspace_lo, self.workspace_hi))
        _check(self.max_speed_m_s > 0 and self.max_angular_speed_rad_s > 0, "teleop.max_speed_m_s/max_angular_speed_rad_s", "must be > 0", (self.max_speed_m_s, self.max_angular_speed_rad_s))
        _check(self.stale_s > 0, "teleop.stale_s", "must be > 0", self.stale_s)
        _check(0 <= self.port < 65536, "teleop.port", "must be a UDP port (0..65535)", self.port)

    def limits(self):  # -> pipeline.teleop.mapping.MappingLimits
        from pipeline.teleop.mapping import MappingLimits

        return MappingLimits(self.workspace_lo, self.workspace_hi, self.max_speed_m_s, self.max_angular_speed_rad_s)


@dataclass(frozen=True)
class TeleopDemoConfig:
    """The `teleop_demo` stage: the simulated VR operator picks and places every object of `split`
    `repeats` times per variant (shared autonomy with the force-adaptive copilot; full teleoperation).

    Operator ranges are [low, high], sampled per session from the project seed. The copilot's
    force-adaptive parameters and the full-teleop hand operator are drawn from the `hand_demos`
    controller and teleop ranges: the same populations as the hand demonstrations.
    """

    split: str = "arm_train"
    max_objects: int = 0  # 0 = every object of the split (the smoke profile takes a few)
    repeats: int = 3  # sessions per object and variant
    variants: tuple[str, ...] = ("shared", "full")
    max_time_s: float = 30.0  # a session that runs longer is cut and counts as a failure
    render: bool = True  # record the three cameras (MCAP and dataset)
    workers: int = 0  # 0 = one per core
    session_hours: float = 1.0  # length of the modelled collection session (trajectories/hour/person)
    operator_reaction_delay_s: Range = (0.2, 0.45)
    operator_mean_speed_m_s: Range = (0.12, 0.25)
    operator_overshoot: Range = (0.0, 0.1)
    operator_position_error_m: Range = (-0.008, 0.008)
    operator_misjudge_prob: float = 0.15  # chance of a large misjudgement of the first pre-grasp
    operator_misjudge_m: Range = (0.02, 0.04)
    operator_tremor_m: Range = (0.0005, 0.002)
    operator_tremor_hz: Range = (6.0, 11.0)

    def __post_init__(self) -> None:
        _check(self.repeats >= 1, "teleop_demo.repeats", "must be >= 1", self.repeats)
        _check(set(self.variants) <= {"shared", "full"} and len(self.variants) >= 1, "teleop_demo.variants", "must list shared and/or full", self.variants)
        _check(0 <= self.operator_misjudge_prob <= 1, "teleop_demo.operator_misjudge_prob", "must be in [0, 1]", self.operator_misjudge_prob)
        _check(self.session_hours > 0, "teleop_demo.session_hours", "must be > 0", self.session_hours)
        _check_ranges(self, "teleop_demo", "operator")

    def operator_ranges(self) -> dict[str, Any]:
        """The simulated VR operator's ranges (pipeline.teleop.vr_operator.sample_params) without the prefix."""
        return _group(self, "operator")


@dataclass(frozen=True)
class BenchConfig:
    """The simulation speed benchmark."""

    ticks: int = 600
    repeats: int = 5


@dataclass(frozen=True)
class Params:
    """All of params.yaml."""

    seed: int = 0
    sim: SimConfig = field(default_factory=SimConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    grasp_check: GraspCheckConfig = field(default_factory=GraspCheckConfig)
    hand_demos: HandDemosConfig = field(default_factory=HandDemosConfig)
    tactile_ae: TactileAEStageConfig = field(default_factory=TactileAEStageConfig)
    lstm_hand: LSTMHandStageConfig = field(default_factory=LSTMHandStageConfig)
    lstm_hand_eval: LSTMHandEvalConfig = field(default_factory=LSTMHandEvalConfig)
    teleop: TeleopConfig = field(default_factory=TeleopConfig)
    teleop_demo: TeleopDemoConfig = field(default_factory=TeleopDemoConfig)
    operator_model: OperatorTimeModel = field(default_factory=OperatorTimeModel)
    bench: BenchConfig = field(default_factory=BenchConfig)


# ---------------------------------------------------------------- loading


class _ValueProblem(Exception):
    def __init__(self, key: str, expected: str, value: Any) -> None:
        self.key, self.expected, self.value = key, expected, value


def _check(ok: bool, key: str, expected: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"key '{key}': {expected}, got {value!r}")


def _check_ranges(cfg: Any, section: str, prefix: str = "") -> None:
    """Every (low, high) tuple field of `cfg` (whose name starts with `prefix`) has low <= high."""
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if f.name.startswith(prefix) and isinstance(value, tuple) and len(value) == 2:
            _check(value[0] <= value[1], f"{section}.{f.name}", "must be [low, high] with low <= high", value)


def _group(cfg: Any, prefix: str) -> dict[str, Any]:
    """The fields of `cfg` named `<prefix>_<key>`, keyed by `<key>`."""
    return {f.name.removeprefix(prefix + "_"): getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name.startswith(prefix + "_")}


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is None:
        return getattr(tp, "__name__", str(tp))
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_type_name(a) for a in get_args(tp))
    args = ", ".join("..." if a is Ellipsis else _type_name(a) for a in get_args(tp))
    return f"{getattr(origin, '__name__', origin)}[{args}]"


def _convert(value: Any, tp: Any, key: str) -> Any:
    """Check `value` against type `tp` and return it in that type (lists become tuples)."""
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise _ValueProblem(key, f"a mapping for section {tp.__name__}", value)
        return _build(tp, value, key)
    if origin is Literal:
        if value not in get_args(tp):
            raise _ValueProblem(key, _type_name(tp), value)
        return value
    if origin in (types.UnionType, typing.Union):
        for arg in get_args(tp):
            try:
                return _convert(value, arg, key)
            except _ValueProblem:
                continue
        raise _ValueProblem(key, _type_name(tp), value)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise _ValueProblem(key, _type_name(tp), value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise _ValueProblem(key, f"{_type_name(tp)} ({len(args)} items)", value)
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict:
        kt, vt = get_args(tp)
        if not isinstance(value, dict):
            raise _ValueProblem(key, _type_name(tp), value)
        return {_convert(k, kt, key): _convert(v, vt, f"{key}.{k}") for k, v in value.items()}
    if tp is type(None):
        if value is not None:
            raise _ValueProblem(key, "null", value)
        return None
    if tp is bool:
        if not isinstance(value, bool):
            raise _ValueProblem(key, "bool", value)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _ValueProblem(key, "int", value)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _ValueProblem(key, "float", value)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise _ValueProblem(key, "str", value)
        return value
    raise TypeError(f"config type {tp!r} at {key} is not supported by the loader")


def _build(cls: type[T], raw: dict[str, Any], prefix: str) -> T:
    hints = get_type_hints(cls)
    # fields marked derived (e.g. a seed the stage derives from the top-level seed) are not params
    names = [f.name for f in dataclasses.fields(cls) if DERIVED not in f.metadata]  # type: ignore[arg-type]
    where = f"section '{prefix}'" if prefix else "the top level"
    unknown = sorted(set(raw) - set(names))
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise ConfigError(
            f"unknown key '{key}' in {where}; allowed keys: {', '.join(names)}"
        )
    missing = [n for n in names if n not in raw]
    if missing:
        key = f"{prefix}.{missing[0]}" if prefix else missing[0]
        raise ConfigError(
            f"missing key '{key}' ({_type_name(hints[missing[0]])}) in {where}"
        )
    values = {}
    for name in names:
        key = f"{prefix}.{name}" if prefix else name
        values[name] = _convert(raw[name], hints[name], key)
    return cls(**values)


def from_dict(cls: type[T], raw: dict[str, Any], source: str = "<dict>", prefix: str = "") -> T:
    """Build dataclass `cls` from a mapping, strictly; errors name `source` and the key."""
    try:
        return _build(cls, raw, prefix)
    except _ValueProblem as p:
        raise ConfigError(
            f"{source}: key '{p.key}': expected {p.expected}, got {p.value!r}"
        ) from None
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: params file not found")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of sections at the top level, got {raw!r}")
    return raw


def load_params(path: str | Path = DEFAULT_PARAMS) -> Params:
    """Load and validate the whole params file."""
    return from_dict(Params, read_yaml(path), source=str(path))


def replace(cfg: T, **changes: Any) -> T:
    """A copy of a frozen config with some fields changed (validated again)."""
    return dataclasses.replace(cfg, **changes)  # type: ignore[type-var]

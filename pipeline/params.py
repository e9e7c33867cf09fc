"""Loading params.yaml strictly into `pipeline.config.Params`.

A missing key, an unknown key or a value of the wrong type is an error that names the file, the
key and the expected type; nothing falls back to a silent default.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import yaml

from pipeline.config import DERIVED, Params
from pipeline.errors import ConfigError

T = TypeVar("T")

DEFAULT_PARAMS = Path("params.yaml")


class _ValueProblem(Exception):
    def __init__(self, key: str, expected: str, value: Any) -> None:
        self.key, self.expected, self.value = key, expected, value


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

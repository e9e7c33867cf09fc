"""dvc.yaml's stages as DVC runs them: a `foreach` stage expanded into one stage per item, named
`<stage>@<item>`, with `${item}` substituted and the `foreach` list read from params.yaml when it is a
`${section.key}` reference (the only templating this project uses)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import ConfigError

REFERENCE = re.compile(r"^\$\{([A-Za-z0-9_.]+)\}$")


def _substitute(value: Any, item: str) -> Any:
    if isinstance(value, str):
        return value.replace("${item}", item)
    if isinstance(value, list):
        return [_substitute(v, item) for v in value]
    if isinstance(value, dict):
        return {_substitute(k, item): _substitute(v, item) for k, v in value.items()}
    return value


def _items(foreach: Any, params: dict, stage: str) -> list[str]:
    if isinstance(foreach, str) and (m := REFERENCE.match(foreach)):
        value: Any = params
        for part in m.group(1).split("."):
            if not isinstance(value, dict) or part not in value:
                raise ConfigError(f"dvc.yaml: stage {stage!r} loops over {foreach}, which params.yaml does not define")
            value = value[part]
        foreach = value
    if not isinstance(foreach, list) or not all(isinstance(v, str) for v in foreach):
        raise ConfigError(f"dvc.yaml: stage {stage!r}: foreach must be a list of names or a ${{params}} reference to one, got {foreach!r}")
    return foreach


def stages(dvc_yaml: str | Path = "dvc.yaml", params_yaml: str | Path | None = None) -> dict[str, dict]:
    """Every stage of `dvc_yaml` by the name `dvc repro` prints (`hand_vla@force` for foreach items).
    A `foreach` over a params reference reads `params_yaml` (default: the params.yaml beside the file)."""
    path = Path(dvc_yaml)
    raw = yaml.safe_load(path.read_text())["stages"]
    out: dict[str, dict] = {}
    params: dict | None = None  # read once, and only if a foreach needs it
    for name, stage in raw.items():
        if "foreach" not in stage:
            out[name] = stage
            continue
        if params is None:
            params = yaml.safe_load(Path(params_yaml or path.with_name("params.yaml")).read_text())
        for item in _items(stage["foreach"], params, name):
            out[f"{name}@{item}"] = _substitute(stage["do"], item)
    return out

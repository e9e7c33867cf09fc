"""Profiles: overrides (profiles/<name>.yaml) deep-merged onto params.yaml, validated as a whole.

`python -m pipeline.profiles smoke` rewrites params.yaml with the smoke profile applied (use it in
a scratch copy or with `dvc exp run`; `git checkout params.yaml` undoes it).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml

from pipeline.config import Params
from pipeline.errors import ConfigError
from pipeline.params import from_dict, read_yaml

PROFILES = Path("profiles")


def merge(base: dict[str, Any], over: dict[str, Any], where: str = "") -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        path = f"{where}.{key}" if where else key
        if key not in base:
            raise ConfigError(f"profile sets unknown key '{path}'")
        out[key] = merge(base[key], value, path) if isinstance(value, dict) else value
    return out


def apply_profile(params_path: Path, profile: str, profiles_dir: Path = PROFILES) -> dict[str, Any]:
    """The merged params mapping (validated); raises ConfigError naming the profile file on problems."""
    path = profiles_dir / f"{profile}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in profiles_dir.glob("*.yaml"))
        raise ConfigError(f"{path}: no such profile; known profiles: {', '.join(known)}")
    try:
        merged = merge(read_yaml(params_path), read_yaml(path))
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    from_dict(Params, merged, source=f"{params_path} + {path}")
    return merged


def main() -> None:
    profile = sys.argv[1] if len(sys.argv) > 1 else "smoke"
    merged = apply_profile(Path("params.yaml"), profile)
    Path("params.yaml").write_text(yaml.safe_dump(merged, sort_keys=False))
    print(f"params.yaml now holds profile {profile!r}")


if __name__ == "__main__":
    main()

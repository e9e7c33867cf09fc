"""Supervised fine-tuning init: copy every matching tensor from a base checkpoint, create the rest fresh, say which."""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from huggingface_hub.constants import CONFIG_NAME, SAFETENSORS_SINGLE_FILE
from lerobot.utils.constants import CHECKPOINTS_DIR, LAST_CHECKPOINT_LINK, PRETRAINED_MODEL_DIR
from safetensors.torch import load_file
from torch import nn

from pipeline.errors import ConfigError

logger = logging.getLogger(__name__)


@dataclass
class InitReport:
    """Which of the policy's tensors came from the base checkpoint and which were created fresh (and why)."""

    base: str
    loaded: list[str] = field(default_factory=list)
    new: dict[str, str] = field(default_factory=dict)  # name -> reason ("absent in base" / shape change)
    unused: list[str] = field(default_factory=list)  # in the base, not in this policy

    def to_json(self, path: Path) -> None:
        path.write_text(json.dumps(asdict(self), indent=2) + "\n")

    def summary(self) -> str:
        def by_module(names: list[str]) -> str:
            counts = Counter(".".join(n.split(".")[:2]) for n in names)
            return ", ".join(f"{m} ({c})" for m, c in sorted(counts.items())) or "-"

        return (
            f"init from {self.base}: loaded {len(self.loaded)} tensors [{by_module(self.loaded)}]; "
            f"new {len(self.new)} [{by_module(list(self.new))}]; unused from base {len(self.unused)}"
        )


def resolve_pretrained_dir(path: str | Path) -> Path:
    """Accept a `pretrained_model` dir, a checkpoint step dir, or a training run dir (uses checkpoints/last)."""
    path = Path(path)
    for candidate in (
        path,
        path / PRETRAINED_MODEL_DIR,
        path / CHECKPOINTS_DIR / LAST_CHECKPOINT_LINK / PRETRAINED_MODEL_DIR,
    ):
        if (candidate / SAFETENSORS_SINGLE_FILE).is_file() and (candidate / CONFIG_NAME).is_file():
            return candidate
    raise ConfigError(
        f"no policy checkpoint at {path}: expected {SAFETENSORS_SINGLE_FILE} and {CONFIG_NAME} there, in "
        f"{PRETRAINED_MODEL_DIR}/, or in {CHECKPOINTS_DIR}/{LAST_CHECKPOINT_LINK}/{PRETRAINED_MODEL_DIR}/"
    )


def init_from_base(policy: nn.Module, base: str | Path, policy_type: str | None = None) -> InitReport:
    """Load every base tensor whose name and shape match into `policy`; leave the others as initialised.

    Trunk and encoders carry over; heads whose shapes depend on the action dims or on whether the
    enhancement is on (action expert in/out projections, condition projection, auxiliary heads,
    E_arm / E_hand) start fresh. Returns and logs exactly which tensors were loaded and which are new.
    """
    base_dir = resolve_pretrained_dir(base)
    base_type = json.loads((base_dir / CONFIG_NAME).read_text()).get("type")
    if policy_type is not None and base_type != policy_type:
        raise ConfigError(
            f"base checkpoint {base_dir} is a {base_type!r} policy; cannot initialise a {policy_type!r}"
        )
    base_state = load_file(str(base_dir / SAFETENSORS_SINGLE_FILE))
    own = policy.state_dict()
    report = InitReport(base=str(base_dir))
    for name, tensor in own.items():
        source = base_state.get(name)
        if source is None:
            report.new[name] = "absent in base"
        elif tuple(source.shape) != tuple(tensor.shape):
            report.new[name] = f"shape {tuple(source.shape)} in base, {tuple(tensor.shape)} here"
    # A layer is loaded whole or not at all: a fresh weight keeps its fresh bias.
    changed_modules = {n.rsplit(".", 1)[0] for n in report.new}
    for name, tensor in own.items():
        if name in report.new:
            continue
        module = name.rsplit(".", 1)[0]
        if module in changed_modules:
            report.new[name] = f"its layer {module} changed shape"
            continue
        own[name] = base_state[name].to(dtype=tensor.dtype)
        report.loaded.append(name)
    report.unused = sorted(set(base_state) - set(own))
    policy.load_state_dict(own)
    logger.info(report.summary())
    logger.info("loaded from base: %s", ", ".join(report.loaded) or "-")
    for name, reason in report.new.items():
        logger.info("new (fresh init): %s [%s]", name, reason)
    if report.unused:
        logger.info("unused from base: %s", ", ".join(report.unused))
    return report

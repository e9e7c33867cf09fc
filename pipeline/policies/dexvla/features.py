"""Which dataset features DexVLA reads, how arm and hand action dims split, and the errors when they don't fit."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from pipeline.data.schema import ARM_PREFIX, HAND_PREFIX, OBS_TACTILE_FORCE, OBS_TACTILE_LATENT  # the data contract
from pipeline.errors import ConfigError

TACTILE_INPUTS = ("none", "force", "force_spatial")
TACTILE_ROUTINGS = ("uniform", "phase_gated")
IMAGE_TOKENS_PREFIX = "observation.image_tokens."


class MissingFeatureError(ConfigError, KeyError):
    """A feature the DexVLA config asks for is absent from the dataset, the batch, or has the wrong shape."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


def camera_key(camera: str) -> str:
    """`wrist` -> `observation.images.wrist`."""
    return f"{OBS_IMAGES}.{camera}"


def camera_name(key: str) -> str:
    """`observation.images.wrist` -> `wrist` (usable as an nn.ModuleDict key: no dots)."""
    return key.removeprefix(f"{OBS_IMAGES}.").replace(".", "_")


def image_tokens_key(key: str) -> str:
    """`observation.images.wrist` -> `observation.image_tokens.wrist`: the frozen encoder's cached tokens of that camera."""
    return f"{IMAGE_TOKENS_PREFIX}{camera_name(key)}"


def _listing(keys: Iterable[str]) -> str:
    keys = sorted(keys)
    return ", ".join(keys) if keys else "(none)"


@dataclass(frozen=True)
class InputSelection:
    """The dataset keys one DexVLA config reads, in token order."""

    image_keys: tuple[str, ...]
    state_key: str | None
    tactile_force_key: str | None
    tactile_latent_key: str | None
    use_language: bool
    extra_state_keys: tuple[str, ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        extra = (self.state_key, *self.extra_state_keys, self.tactile_force_key, self.tactile_latent_key)
        return self.image_keys + tuple(k for k in extra if k is not None)


def select_inputs(
    input_features: Mapping[str, PolicyFeature],
    cameras: Sequence[str] | None,
    use_state: bool,
    tactile: str,
    use_language: bool,
    extra_state: Sequence[str] = (),
) -> InputSelection:
    """Resolve a config's input choices against the features a dataset offers (`extra_state`: more
    1-D observation features, each its own token).

    Raises MissingFeatureError naming the key when a requested feature is not there.
    """
    visual = [k for k, ft in input_features.items() if ft.type is FeatureType.VISUAL]
    if cameras is None:
        image_keys = tuple(sorted(visual))
    else:
        image_keys = tuple(camera_key(c) for c in cameras)
        for key in image_keys:
            if key not in visual:
                raise MissingFeatureError(
                    f"DexVLA config lists camera {camera_name(key)!r}, which reads {key!r}, but the dataset "
                    f"has no such image feature; its cameras are: {_listing(camera_name(k) for k in visual)}. "
                    "Fix `cameras` in the policy config or record that camera."
                )

    def need(key: str, why: str, rank: int) -> str:
        if key not in input_features:
            obs = [k for k in input_features if k.startswith("observation.")]
            raise MissingFeatureError(
                f"DexVLA config {why} reads {key!r}, but the dataset has no such feature; its observation "
                f"features are: {_listing(obs)}. Change the policy config or use a dataset that records it."
            )
        shape = tuple(input_features[key].shape)
        if len(shape) != rank:
            raise MissingFeatureError(f"feature {key!r} has shape {shape}; DexVLA expects {rank} dimensions")
        return key

    if tactile not in TACTILE_INPUTS:
        raise ConfigError(f"tactile={tactile!r}; choose one of {TACTILE_INPUTS}")
    state_key = need(OBS_STATE, "use_state=True", 1) if use_state else None
    force_key = need(OBS_TACTILE_FORCE, f"tactile={tactile!r}", 2) if tactile != "none" else None
    latent_key = need(OBS_TACTILE_LATENT, f"tactile={tactile!r}", 2) if tactile == "force_spatial" else None
    if force_key and input_features[force_key].shape[-1] != 3:
        raise MissingFeatureError(
            f"{force_key!r} has shape {tuple(input_features[force_key].shape)}; expected (5, 3)"
        )
    if force_key and latent_key and input_features[force_key].shape[0] != input_features[latent_key].shape[0]:
        raise MissingFeatureError(
            f"{force_key!r} {tuple(input_features[force_key].shape)} and {latent_key!r} "
            f"{tuple(input_features[latent_key].shape)} disagree on the number of fingertips"
        )
    extra = tuple(need(k, f"extra_state={list(extra_state)}", 1) for k in extra_state)
    selection = InputSelection(image_keys, state_key, force_key, latent_key, use_language, extra)
    if not selection.keys and not use_language:
        raise ConfigError("DexVLA config selects no inputs: enable cameras, language, state or tactile")
    return selection


@dataclass(frozen=True)
class ArmHandSplit:
    """Indices of the arm and hand sub-actions inside the action vector, from the dataset's feature names."""

    arm: tuple[int, ...]
    hand: tuple[int, ...]

    @classmethod
    def from_names(cls, names: Sequence[str] | None, action_dim: int) -> ArmHandSplit:
        """Split `action` dims by their `arm.` / `hand.` name prefixes.

        Raises ConfigError when names are missing, of the wrong length, or name a dim that is neither.
        """
        if names is None:
            raise ConfigError(
                "feature_enhancement needs the action feature names to split arm from hand dims; set "
                "`action_feature_names` (make_policy and pipeline.policies.train fill it from the "
                f"dataset's {ACTION!r} feature 'names')"
            )
        if len(names) != action_dim:
            raise ConfigError(f"{len(names)} action_feature_names for an action of dimension {action_dim}")
        arm = tuple(i for i, n in enumerate(names) if n.startswith(ARM_PREFIX))
        hand = tuple(i for i, n in enumerate(names) if n.startswith(HAND_PREFIX))
        other = [n for n in names if not n.startswith((ARM_PREFIX, HAND_PREFIX))]
        if other or not arm or not hand:
            raise ConfigError(
                f"feature_enhancement needs every action dim named '{ARM_PREFIX}*' or '{HAND_PREFIX}*' "
                f"with at least one of each; got arm={len(arm)}, hand={len(hand)}, unprefixed={other}. "
                "Turn feature_enhancement off for a hand-only policy."
            )
        return cls(arm, hand)


def check_batch(batch: Mapping[str, object], keys: Iterable[str]) -> None:
    """Raise MissingFeatureError naming every expected key the batch lacks."""
    missing = [k for k in keys if k not in batch]
    if missing:
        raise MissingFeatureError(
            f"batch lacks {missing} that this DexVLA policy was configured with; it has: {_listing(map(str, batch))}. "
            "Run the batch through the policy's preprocessor and check the observation keys."
        )

"""Tactile latents f^{tac-s} as a feature: one featuriser, owned by a LeRobot processor step, for datasets and rollouts.

`TactileLatentStep` holds the tactile autoencoder (weights, normalisation, the checkpoint's sha256) and
maps raw taxels `observation.tactile.raw` (..., 5, 10, 12, 3) N to `observation.tactile.latent`
(..., 5, 128) float32. The same `latents` call featurises a whole dataset offline
(`tactile_dataset.featurise_dataset`: a derived dataset) and one observation per tick in a rollout
(the step in the policy's preprocessor, see lerobot_slot.py), and both give the same bits.

Why not `TactileEncoder.encode` on a batch: a CPU matrix product picks its kernel by row count, so
the final projection of a (B x 5)-row batch and of one frame's 5 rows differ in the last bit (measured:
90 % of the values, up to 3e-5). The convolutions are batch-invariant; the projection here is one
5-row product per frame (`torch.bmm`), whatever the batch, so a latent depends on its own frame only.
A bmm of a single matrix runs MKL's threaded product, whose split depends on the thread count; from
two matrices on, each runs on one thread: a lone frame is paired with itself, and the latents are the
same bits at any thread count (checked for 1-8 threads).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, ProcessorStepRegistry
from torch import Tensor, nn

from pipeline.config import TactileAEConfig
from pipeline.data.schema import OBS_TACTILE_LATENT, OBS_TACTILE_RAW, FeatureSpec, tactile_latent_feature
from pipeline.errors import ConfigError
from pipeline.policies.hand_data import InputShapeError, check_trailing_shape
from pipeline.policies.tactile_ae import TactileAutoencoder, TactileEncoder

STEP_NAME = "dexcopilot_tactile_latent"
FEATURISER_VERSION = 1  # bump when `latents` computes anything differently
_CHUNK_FRAMES = 2048  # frames per forward pass: bounds memory on long recordings


def checkpoint_sha256(path: str | Path) -> str:
    """sha256 of a checkpoint file: the identity of the autoencoder a dataset or a policy was featurised with."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def latents(encoder: TactileEncoder, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
    """Raw tactile (..., tips, rows, cols, 3) N -> f^{tac-s} (..., tips, latent_dim) float32, batch-invariant.

    A frame is the last `tips` maps; every frame's latents are bitwise the same whether it comes alone (a
    rollout tick) or among thousands (a dataset). Returns the input's kind (numpy or torch, same device).
    """
    if raw.ndim < 4:
        raise InputShapeError(f"raw tactile has shape {tuple(raw.shape)}; expected (..., tips, {', '.join(map(str, encoder.map_shape))})")
    check_trailing_shape("raw tactile", tuple(raw.shape), encoder.map_shape, "fingertips x taxel rows x columns x [normal, shear_1, shear_2] N")
    *convs, projection = encoder.model.encoder
    if not isinstance(projection, nn.Linear):
        raise ConfigError(f"the tactile autoencoder's encoder must end with a Linear projection, found {type(projection).__name__}")
    trunk = nn.Sequential(*convs)
    as_numpy = isinstance(raw, np.ndarray)
    t = torch.from_numpy(np.array(raw, dtype=np.float32, copy=True)) if as_numpy else raw.to(torch.float32)
    lead, tips = tuple(t.shape[:-4]), int(t.shape[-4])
    frames = t.reshape(-1, tips, *encoder.map_shape)
    weight_t = projection.weight.t()
    parts = []
    with torch.no_grad():  # not inference_mode: the latents may feed a training graph
        for start in range(0, len(frames), _CHUNK_FRAMES):
            chunk = frames[start : start + _CHUNK_FRAMES]
            h = trunk(encoder.to_model_maps(chunk.reshape(-1, *encoder.map_shape))).reshape(len(chunk), tips, -1)
            lone = len(chunk) == 1
            h = torch.cat([h, h]) if lone else h
            z = torch.bmm(h, weight_t.expand(len(h), *weight_t.shape)) + projection.bias
            parts.append(z[:1] if lone else z)
    out = torch.cat(parts) if parts else torch.zeros((0, tips, encoder.config.latent_dim), device=t.device)
    out = out.reshape(*lead, tips, encoder.config.latent_dim)
    return out.cpu().numpy() if as_numpy else out


@dataclass
@ProcessorStepRegistry.register(name=STEP_NAME)
class TactileLatentStep(ObservationProcessorStep):
    """Adds `latent_key` (tips, latent_dim) float32 from `raw_key` (tips, rows, cols, 3) N, for one
    observation or a batch. It owns the autoencoder: config and weights are saved with the pipeline it is
    in (`policy_preprocessor.json` + a `.safetensors` file), so a policy checkpoint carries its own.

    An observation that already holds `latent_key` (a batch from a featurised dataset) passes unchanged.
    Build it with `from_checkpoint`; a step built from its config alone has no weights until its
    pipeline loads its state, and refuses to run before.
    """

    raw_key: str = OBS_TACTILE_RAW
    latent_key: str = OBS_TACTILE_LATENT
    latent_dim: int = 128
    channels: tuple[int, int] = (16, 32)
    map_shape: tuple[int, int, int] = (10, 12, 3)
    checkpoint_sha256: str = ""
    encoder: TactileEncoder = field(init=False, repr=False)
    _loaded: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        self.channels = tuple(int(c) for c in self.channels)  # type: ignore[assignment]
        self.map_shape = tuple(int(v) for v in self.map_shape)  # type: ignore[assignment]
        config = TactileAEConfig(latent_dim=int(self.latent_dim), channels=self.channels)
        with torch.random.fork_rng(devices=[]):  # placeholder weights until loaded: leave the caller's RNG stream alone
            model = TactileAutoencoder(config, self.map_shape)
        self.encoder = TactileEncoder(config, self.map_shape, model, np.ones(3, np.float32))

    @classmethod
    def from_checkpoint(cls, path: str | Path, raw_key: str = OBS_TACTILE_RAW, latent_key: str = OBS_TACTILE_LATENT) -> TactileLatentStep:
        """The step for the autoencoder saved at `path` (models/tactile_ae/encoder.pt)."""
        with torch.random.fork_rng(devices=[]):  # loading builds a network first, which draws from the global RNG
            encoder = TactileEncoder.load(path)
        step = cls(raw_key, latent_key, encoder.config.latent_dim, encoder.config.channels, encoder.map_shape, checkpoint_sha256(path))
        step.encoder, step._loaded = encoder, True
        return step

    @property
    def short_digest(self) -> str:
        return self.checkpoint_sha256[:12]

    def latents(self, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """`latents(self.encoder, raw)`: the featurisation both paths run."""
        if not self._loaded:
            raise ConfigError(
                f"the {STEP_NAME} step has no autoencoder weights: build it with TactileLatentStep.from_checkpoint(path) "
                "or load it with the pipeline it was saved in"
            )
        return latents(self.encoder, raw)

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        if self.latent_key in observation:
            return observation
        if self.raw_key not in observation:
            raise ConfigError(f"the {STEP_NAME} step computes {self.latent_key!r} from {self.raw_key!r}, which the observation lacks; it has {sorted(observation)}")
        raw = observation[self.raw_key]
        raw = raw if isinstance(raw, Tensor) else torch.from_numpy(np.asarray(raw, dtype=np.float32))
        if next(self.encoder.model.parameters()).device != raw.device:
            self.encoder.to(raw.device)
        return {**observation, self.latent_key: self.latents(raw)}

    def get_config(self) -> dict[str, Any]:
        return {"raw_key": self.raw_key, "latent_key": self.latent_key, "latent_dim": int(self.latent_dim), "channels": list(self.channels),
                "map_shape": list(self.map_shape), "checkpoint_sha256": self.checkpoint_sha256}  # fmt: skip

    def state_dict(self) -> dict[str, Tensor]:
        model = {f"model.{k}": v.detach().cpu().contiguous() for k, v in self.encoder.model.state_dict().items()}
        return {"taxel_scale": torch.from_numpy(self.encoder.taxel_scale.copy()), **model}

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        model = {k.removeprefix("model."): v for k, v in state.items() if k.startswith("model.")}
        self.encoder.model.load_state_dict(model)
        self.encoder = TactileEncoder(self.encoder.config, self.map_shape, self.encoder.model, state["taxel_scale"].numpy())
        self._loaded = True

    def transform_features(self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        obs = features.get(PipelineFeatureType.OBSERVATION, {})
        if self.raw_key in obs and self.latent_key not in obs:
            obs[self.latent_key] = PolicyFeature(type=FeatureType.STATE, shape=(int(obs[self.raw_key].shape[0]), int(self.latent_dim)))
        return features


def find_step(pipeline: Any) -> TactileLatentStep | None:
    """The tactile latent step of a processor pipeline, if it has one."""
    return next((s for s in getattr(pipeline, "steps", ()) if isinstance(s, TactileLatentStep)), None)


def with_step(pipeline: Any, step: TactileLatentStep) -> Any:
    """A copy of a preprocessor pipeline with `step` first (the pipeline given is left as it is)."""
    return dataclasses.replace(pipeline, steps=[step, *pipeline.steps])


def latent_feature(fingers: tuple[str, ...] | list[str], step: TactileLatentStep) -> FeatureSpec:
    """The schema feature the step produces for a hand with these fingertips."""
    return tactile_latent_feature(fingers, int(step.latent_dim))

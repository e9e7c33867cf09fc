"""The tactile convolutional autoencoder: one fingertip's 10 x 12 x 3 taxel map -> a 128-d spatial latent f^{tac-s}.

One autoencoder is shared by the five fingertips. `TactileEncoder` is what later stages use: it holds the
network and the per-axis normalisation, loads from one file, and turns raw tactile (..., 5, 10, 12, 3)
in newtons into `observation.tactile.latent` (..., 5, 128). Training lives in `tactile_ae_train`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar, overload

import numpy as np
import torch
from torch import Tensor, nn

from pipeline.policies.hand_configs import TactileAEConfig  # noqa: F401 (re-exported)
from pipeline.errors import ConfigError
from pipeline.policies.hand_data import (
    TAXEL_AXES,
    TAXEL_COLS,
    TAXEL_ROWS,
    TAXEL_SHAPE,
    check_trailing_shape,
    read_checkpoint,
    write_checkpoint,
)

CHECKPOINT_FORMAT = "dexcopilot.tactile_ae"
CHECKPOINT_VERSION = 1
MAP_SHAPE = (TAXEL_ROWS, TAXEL_COLS, TAXEL_AXES)  # one fingertip, channel-last as recorded
_ENCODE_CHUNK = 8192  # maps per forward pass when encoding long recordings

ArrayT = TypeVar("ArrayT", np.ndarray, Tensor)


class TactileAutoencoder(nn.Module):
    """Normalised taxel maps (B, 3, 10, 12) -> latents (B, latent_dim) -> reconstructions (B, 3, 10, 12)."""

    def __init__(self, config: TactileAEConfig) -> None:
        super().__init__()
        c_full, c_half = config.channels
        half = (TAXEL_ROWS // 2, TAXEL_COLS // 2)
        flat = c_half * half[0] * half[1]
        self.encoder = nn.Sequential(
            nn.Conv2d(TAXEL_AXES, c_full, 3, padding=1),
            nn.GELU(),
            nn.Conv2d(c_full, c_half, 3, stride=2, padding=1),
            nn.GELU(),
            nn.Conv2d(c_half, c_half, 3, padding=1),
            nn.GELU(),
            nn.Flatten(),
            nn.Linear(flat, config.latent_dim),
        )
        self.decoder = nn.Sequential(
            nn.Linear(config.latent_dim, flat),
            nn.Unflatten(1, (c_half, *half)),
            nn.GELU(),
            nn.Conv2d(c_half, c_half, 3, padding=1),
            nn.GELU(),
            nn.ConvTranspose2d(c_half, c_full, 4, stride=2, padding=1),
            nn.GELU(),
            nn.Conv2d(c_full, TAXEL_AXES, 3, padding=1),
        )

    def forward(self, maps: Tensor) -> tuple[Tensor, Tensor]:
        """maps (B, 3, 10, 12) normalised -> (reconstruction (B, 3, 10, 12), latent (B, latent_dim))."""
        latent = self.encoder(maps)
        return self.decoder(latent), latent


class TactileEncoder:
    """The trained autoencoder with its normalisation: raw taxels in newtons in, f^{tac-s} latents out.

    Normalisation divides each axis [normal, shear_1, shear_2] by its RMS over the training contact maps
    (no centring): a no-contact map stays exactly zero, and the scale is set by contacts rather than by
    the empty maps that make up most frames.
    """

    def __init__(self, config: TactileAEConfig, model: TactileAutoencoder, taxel_scale: np.ndarray) -> None:
        scale = np.asarray(taxel_scale, dtype=np.float32)
        if scale.shape != (TAXEL_AXES,) or not np.all(scale > 0):
            raise ConfigError(f"taxel_scale must be ({TAXEL_AXES},) positive newtons, got {scale}")
        self.config = config
        self.model = model.eval()
        self.taxel_scale = scale  # (3,) N

    @classmethod
    def create(cls, config: TactileAEConfig, taxel_scale: np.ndarray, seed: int) -> TactileEncoder:
        """A freshly initialised encoder; weights depend only on `seed`."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            model = TactileAutoencoder(config)
        return cls(config, model, taxel_scale)

    # ------------------------------------------------------------ tensors in the model's layout

    def to_model_maps(self, maps: Tensor) -> Tensor:
        """(M, 10, 12, 3) newtons -> (M, 3, 10, 12) normalised, as the network reads them."""
        scale = torch.as_tensor(self.taxel_scale, device=maps.device)
        return (maps.to(torch.float32) / scale).permute(0, 3, 1, 2).contiguous()

    def from_model_maps(self, maps: Tensor) -> Tensor:
        """(M, 3, 10, 12) normalised -> (M, 10, 12, 3) newtons."""
        scale = torch.as_tensor(self.taxel_scale, device=maps.device)
        return maps.permute(0, 2, 3, 1) * scale

    # ------------------------------------------------------------ public API on raw tactile

    @overload
    def encode(self, raw: np.ndarray) -> np.ndarray: ...
    @overload
    def encode(self, raw: Tensor) -> Tensor: ...
    def encode(self, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Raw tactile (..., 5, 10, 12, 3) float, newtons -> f^{tac-s} (..., 5, latent_dim) float32.

        Returns the input's kind (numpy array or torch tensor). No gradients; the model stays in eval mode.
        """
        check_trailing_shape("raw tactile", tuple(raw.shape), TAXEL_SHAPE, _RAW_MEANING)
        return self.encode_maps(raw)

    @overload
    def encode_maps(self, maps: np.ndarray) -> np.ndarray: ...
    @overload
    def encode_maps(self, maps: Tensor) -> Tensor: ...
    def encode_maps(self, maps: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Single-fingertip maps (..., 10, 12, 3) newtons -> latents (..., latent_dim) float32."""
        check_trailing_shape("taxel maps", tuple(maps.shape), MAP_SHAPE, _MAP_MEANING)
        return self._apply(maps, self.model.encoder, (self.config.latent_dim,))

    @overload
    def reconstruct(self, raw: np.ndarray) -> np.ndarray: ...
    @overload
    def reconstruct(self, raw: Tensor) -> Tensor: ...
    def reconstruct(self, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Maps (..., 10, 12, 3) newtons (any leading dims, e.g. (..., 5)) -> reconstructions (same shape, N)."""
        check_trailing_shape("taxel maps", tuple(raw.shape), MAP_SHAPE, _MAP_MEANING)
        return self._apply(raw, lambda m: self.model(m)[0], None)

    def to(self, device: str | torch.device) -> TactileEncoder:
        """Move the network to `device` (torch inputs must then live there too); returns self."""
        self.model.to(device)
        return self

    def _apply(self, x: ArrayT, fn: Callable[[Tensor], Tensor], out_tail: tuple[int, ...] | None) -> ArrayT:
        # no_grad rather than inference_mode: returned tensors may feed a training graph downstream.
        as_numpy = isinstance(x, np.ndarray)
        t = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)) if as_numpy else x
        lead = tuple(t.shape[: t.dim() - len(MAP_SHAPE)])
        flat = t.reshape(-1, *MAP_SHAPE)
        parts = []
        with torch.no_grad():
            for start in range(0, len(flat), _ENCODE_CHUNK):
                out = fn(self.to_model_maps(flat[start : start + _ENCODE_CHUNK]))
                parts.append(out if out_tail is not None else self.from_model_maps(out))
        tail = out_tail if out_tail is not None else MAP_SHAPE
        dev = flat.device
        y = torch.cat(parts) if parts else torch.zeros((0, *tail), device=dev)
        y = y.reshape(*lead, *tail).to(torch.float32)
        return y.cpu().numpy() if as_numpy else y  # type: ignore[return-value]

    # ------------------------------------------------------------ one file

    def save(self, path: str | Path) -> Path:
        """Write config, weights and normalisation to one torch file; returns the path."""
        return write_checkpoint(
            path,
            CHECKPOINT_FORMAT,
            CHECKPOINT_VERSION,
            {
                "config": dataclasses.asdict(self.config),
                "taxel_scale": torch.from_numpy(self.taxel_scale.copy()),
                "state_dict": self.model.state_dict(),
            },
        )

    @classmethod
    def load(cls, path: str | Path) -> TactileEncoder:
        """Read a file written by `save` (tensors and plain values only: loaded with weights_only)."""
        blob = read_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION)
        raw_cfg = dict(blob["config"])
        config = TactileAEConfig(**{**raw_cfg, "channels": tuple(raw_cfg["channels"])})
        model = TactileAutoencoder(config)
        model.load_state_dict(blob["state_dict"])
        return cls(config, model, blob["taxel_scale"].numpy())


_RAW_MEANING = "raw tactile of 5 fingertips x 10 x 12 taxels x [normal, shear_1, shear_2] in newtons"
_MAP_MEANING = "one fingertip's 10 x 12 taxels x [normal, shear_1, shear_2] in newtons"

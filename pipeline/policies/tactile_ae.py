"""The tactile convolutional autoencoder: one fingertip's taxel map (10 x 12 x 3 on both hands) -> a
128-d spatial latent f^{tac-s}.

One autoencoder is shared by the fingertips. `TactileEncoder` is what later stages use: it holds the
network and the per-axis normalisation, loads from one file, and turns raw tactile (..., 5, 10, 12, 3)
in newtons into `observation.tactile.latent` (..., 5, 128). The grid comes from the hand's pad
(`HandDims.map_shape`) and is stored with the weights. Training lives in `tactile_ae_train`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar, overload

import numpy as np
import torch
from torch import Tensor, nn

from pipeline.config import TactileAEConfig
from pipeline.errors import ConfigError
from pipeline.policies.hand_data import TAXEL_AXES, InputShapeError, check_trailing_shape, read_checkpoint, write_checkpoint

CHECKPOINT_FORMAT = "dexcopilot.tactile_ae"
CHECKPOINT_VERSION = 2  # 2: the taxel grid is stored with the weights
MapShape = tuple[int, int, int]  # (rows, cols, 3): one fingertip, channel-last as recorded
_ENCODE_CHUNK = 8192  # maps per forward pass when encoding long recordings

ArrayT = TypeVar("ArrayT", np.ndarray, Tensor)


class TactileAutoencoder(nn.Module):
    """Normalised taxel maps (B, 3, rows, cols) -> latents (B, latent_dim) -> reconstructions (B, 3, rows, cols)."""

    def __init__(self, config: TactileAEConfig, map_shape: MapShape) -> None:
        super().__init__()
        rows, cols, axes = map_shape
        if rows % 2 or cols % 2 or axes != TAXEL_AXES:  # the stride-2 bottleneck halves the grid exactly
            raise ConfigError(f"the tactile autoencoder needs an even taxel grid (rows, cols, 3), got {map_shape}")
        c_full, c_half = config.channels
        half = (rows // 2, cols // 2)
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
        """maps (B, 3, rows, cols) normalised -> (reconstruction (B, 3, rows, cols), latent (B, latent_dim))."""
        latent = self.encoder(maps)
        return self.decoder(latent), latent


class TactileEncoder:
    """The trained autoencoder with its normalisation: raw taxels in newtons in, f^{tac-s} latents out.

    Normalisation divides each axis [normal, shear_1, shear_2] by its RMS over the training contact maps
    (no centring): a no-contact map stays exactly zero, and the scale is set by contacts rather than by
    the empty maps that make up most frames.
    """

    def __init__(self, config: TactileAEConfig, map_shape: MapShape, model: TactileAutoencoder, taxel_scale: np.ndarray) -> None:
        scale = np.asarray(taxel_scale, dtype=np.float32)
        if scale.shape != (TAXEL_AXES,) or not np.all(scale > 0):
            raise ConfigError(f"taxel_scale must be ({TAXEL_AXES},) positive newtons, got {scale}")
        self.config = config
        self.map_shape: MapShape = tuple(map_shape)  # type: ignore[assignment]
        self.model = model.eval()
        self.taxel_scale = scale  # (3,) N

    @classmethod
    def create(cls, config: TactileAEConfig, map_shape: MapShape, taxel_scale: np.ndarray, seed: int) -> TactileEncoder:
        """A freshly initialised encoder for maps of `map_shape` (rows, cols, 3); weights depend only on `seed`."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            model = TactileAutoencoder(config, map_shape)
        return cls(config, map_shape, model, taxel_scale)

    # ------------------------------------------------------------ tensors in the model's layout

    def to_model_maps(self, maps: Tensor) -> Tensor:
        """(M, rows, cols, 3) newtons -> (M, 3, rows, cols) normalised, as the network reads them."""
        scale = torch.as_tensor(self.taxel_scale, device=maps.device)
        return (maps.to(torch.float32) / scale).permute(0, 3, 1, 2).contiguous()

    def from_model_maps(self, maps: Tensor) -> Tensor:
        """(M, 3, rows, cols) normalised -> (M, rows, cols, 3) newtons."""
        scale = torch.as_tensor(self.taxel_scale, device=maps.device)
        return maps.permute(0, 2, 3, 1) * scale

    # ------------------------------------------------------------ public API on raw tactile

    @overload
    def encode(self, raw: np.ndarray) -> np.ndarray: ...
    @overload
    def encode(self, raw: Tensor) -> Tensor: ...
    def encode(self, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Raw tactile (..., tips, rows, cols, 3) float, newtons -> f^{tac-s} (..., tips, latent_dim) float32.

        Returns the input's kind (numpy array or torch tensor). No gradients; the model stays in eval mode.
        """
        if raw.ndim < 4:
            raise InputShapeError(f"raw tactile has shape {tuple(raw.shape)}; expected (..., tips, {', '.join(map(str, self.map_shape))}): {_RAW_MEANING}")
        check_trailing_shape("raw tactile", tuple(raw.shape), self.map_shape, _RAW_MEANING)
        return self.encode_maps(raw)

    @overload
    def encode_maps(self, maps: np.ndarray) -> np.ndarray: ...
    @overload
    def encode_maps(self, maps: Tensor) -> Tensor: ...
    def encode_maps(self, maps: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Single-fingertip maps (..., rows, cols, 3) newtons -> latents (..., latent_dim) float32."""
        check_trailing_shape("taxel maps", tuple(maps.shape), self.map_shape, _MAP_MEANING)
        return self._apply(maps, self.model.encoder, (self.config.latent_dim,))

    @overload
    def reconstruct(self, raw: np.ndarray) -> np.ndarray: ...
    @overload
    def reconstruct(self, raw: Tensor) -> Tensor: ...
    def reconstruct(self, raw: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Maps (..., rows, cols, 3) newtons (any leading dims, e.g. (..., 5)) -> reconstructions (same shape, N)."""
        check_trailing_shape("taxel maps", tuple(raw.shape), self.map_shape, _MAP_MEANING)
        return self._apply(raw, lambda m: self.model(m)[0], None)

    def to(self, device: str | torch.device) -> TactileEncoder:
        """Move the network to `device` (torch inputs must then live there too); returns self."""
        self.model.to(device)
        return self

    def _apply(self, x: ArrayT, fn: Callable[[Tensor], Tensor], out_tail: tuple[int, ...] | None) -> ArrayT:
        # no_grad rather than inference_mode: returned tensors may feed a training graph downstream.
        as_numpy = isinstance(x, np.ndarray)
        t = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)) if as_numpy else x
        lead = tuple(t.shape[: t.dim() - len(self.map_shape)])
        flat = t.reshape(-1, *self.map_shape)
        parts = []
        with torch.no_grad():
            for start in range(0, len(flat), _ENCODE_CHUNK):
                out = fn(self.to_model_maps(flat[start : start + _ENCODE_CHUNK]))
                parts.append(out if out_tail is not None else self.from_model_maps(out))
        tail = out_tail if out_tail is not None else self.map_shape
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
                "map_shape": list(self.map_shape),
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
        map_shape: MapShape = tuple(int(v) for v in blob["map_shape"])  # type: ignore[assignment]
        model = TactileAutoencoder(config, map_shape)
        model.load_state_dict(blob["state_dict"])
        return cls(config, map_shape, model, blob["taxel_scale"].numpy())


_RAW_MEANING = "raw tactile per fingertip x taxel rows x columns x [normal, shear_1, shear_2] in newtons"
_MAP_MEANING = "one fingertip's taxel rows x columns x [normal, shear_1, shear_2] in newtons"

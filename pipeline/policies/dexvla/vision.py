"""Per-camera vision: a small CNN trained from scratch that turns an image into a few tokens; augmentation."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn


class ImageAugmentation(nn.Module):
    """Random shift (pad by replication, crop back, as in DrQ) and brightness/contrast jitter.

    Active only in training mode, so rollouts and validation see the images as recorded.
    """

    def __init__(self, max_shift_px: int, color_jitter: float) -> None:
        super().__init__()
        if max_shift_px < 0 or not 0.0 <= color_jitter < 1.0:
            raise ValueError(
                f"max_shift_px={max_shift_px} must be >= 0 and color_jitter={color_jitter} in [0, 1)"
            )
        self.max_shift_px = max_shift_px
        self.color_jitter = color_jitter

    def forward(self, images: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """images: (B, 3, H, W) float in [0, 1] -> same shape, augmented per sample (draws from `generator`)."""
        if not self.training:
            return images
        b, _, h, w = images.shape
        if self.max_shift_px > 0:
            p = self.max_shift_px
            padded = nn.functional.pad(images, (p, p, p, p), mode="replicate").permute(0, 2, 3, 1)
            oy = torch.randint(0, 2 * p + 1, (b, 1), device=images.device, generator=generator)
            ox = torch.randint(0, 2 * p + 1, (b, 1), device=images.device, generator=generator)
            rows = (oy + torch.arange(h, device=images.device))[:, :, None]  # (B, H, 1)
            cols = (ox + torch.arange(w, device=images.device))[:, None, :]  # (B, 1, W)
            batch = torch.arange(b, device=images.device)[:, None, None]
            images = padded[batch, rows, cols].permute(0, 3, 1, 2)
        if self.color_jitter > 0:
            j = self.color_jitter
            contrast = torch.empty(b, 1, 1, 1, device=images.device).uniform_(1 - j, 1 + j, generator=generator)
            brightness = torch.empty(b, 1, 1, 1, device=images.device).uniform_(1 - j, 1 + j, generator=generator)
            mean = images.mean(dim=(1, 2, 3), keepdim=True)
            images = (((images - mean) * contrast + mean) * brightness).clamp(0.0, 1.0)
        return images


class CameraEncoder(nn.Module):
    """Patchify stem (4x4, stride 4) -> 3x3 stride-2 convs -> pooling to a token grid -> projection + position.

    (B, 3, H, W) float in [0, 1] -> (B, grid_h * grid_w, dim) image tokens. At 96x128 the default
    channels [32, 64, 64] give a 6x8 map before pooling; the stem keeps one-core inference near 1 ms.
    """

    def __init__(self, channels: Sequence[int], token_grid: Sequence[int], dim: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(channels):
            conv = (
                nn.Conv2d(c_in, c_out, kernel_size=4, stride=4)
                if i == 0
                else nn.Conv2d(c_in, c_out, kernel_size=3, stride=2, padding=1)
            )
            layers += [
                conv,
                nn.GroupNorm(num_groups=_groups(c_out), num_channels=c_out),
                nn.GELU(),
            ]
            c_in = c_out
        self.backbone = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d(tuple(token_grid))
        self.proj = nn.Linear(c_in, dim)
        n_tokens = int(token_grid[0]) * int(token_grid[1])
        self.position_embedding = nn.Parameter(torch.randn(1, n_tokens, dim) * 0.02)

    @property
    def n_tokens(self) -> int:
        return self.position_embedding.shape[1]

    def forward(self, images: Tensor) -> Tensor:
        """images: (B, 3, H, W) float in [0, 1] -> (B, n_tokens, dim)."""
        features = self.pool(self.backbone(images * 2.0 - 1.0))  # (B, C, gh, gw)
        tokens = features.flatten(2).transpose(1, 2)  # (B, gh * gw, C)
        return self.proj(tokens) + self.position_embedding


def _groups(channels: int) -> int:
    for g in (8, 4, 2):
        if channels % g == 0:
            return g
    return 1

"""Per-camera vision: a small CNN trained from scratch that turns an image into a few tokens; augmentation."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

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
        if self.max_shift_px > 0:
            images = self.shift(images.permute(0, 2, 3, 1), generator).permute(0, 3, 1, 2)
        return self.jitter(images, generator)

    def augment_frames(self, frames: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """frames: (B, H, W, 3) uint8 -> (B, 3, H, W) float in [0, 1], augmented: the same values, draws and
        memory layout as `forward(frames.permute(0, 3, 1, 2).float() / 255)`, with the shift done on the
        bytes (a quarter of the memory traffic)."""
        return next(self.augment_frame_chunks(frames, generator, chunk=max(1, frames.shape[0])))

    def augment_frame_chunks(self, frames: Tensor, generator: torch.Generator | None, chunk: int) -> Iterator[Tensor]:
        """`augment_frames(frames, generator)` in consecutive pieces (`chunks(B, chunk)`): every random draw
        is made for the whole batch first, in the same order, so the pieces joined are that batch's
        augmentation (each piece's jitter mean is its own samples'). The token cache's path: pieces of a
        few dozen images stay in the CPU's caches where a 256-image batch does not."""
        b = frames.shape[0]
        offsets = self._offsets(b, frames.device, generator) if self.max_shift_px > 0 else None
        factors = self._jitter_factors(b, frames.device, generator) if self.color_jitter > 0 else None
        for start, stop in chunks(b, chunk):
            x = frames[start:stop]
            if offsets is not None:
                x = self._crop(x, offsets[0][start:stop], offsets[1][start:stop])
            x = x.permute(0, 3, 1, 2).float() / 255
            yield x if factors is None else _jitter(x, factors[0][start:stop], factors[1][start:stop])

    def shift(self, images: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """(B, H, W, C) of any dtype -> (B, H, W, C) contiguous: each image padded by edge replication and
        cropped back at a random offset (DrQ's shift). Equal to indexing the padded batch per pixel, which
        cost ~16 ms per 32 images against ~3 here."""
        return self._crop(images, *self._offsets(images.shape[0], images.device, generator))

    def jitter(self, images: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """(B, 3, H, W) float -> brightness/contrast jitter per sample, clamped to [0, 1] (as is without jitter)."""
        if self.color_jitter <= 0:
            return images
        return _jitter(images, *self._jitter_factors(images.shape[0], images.device, generator))

    def _offsets(self, b: int, device: torch.device, generator: torch.Generator | None) -> tuple[list[int], list[int]]:
        """The shift's draws for b images: (row offsets, column offsets) into the padded image."""
        p = self.max_shift_px
        oy = torch.randint(0, 2 * p + 1, (b, 1), device=device, generator=generator)[:, 0].tolist()
        ox = torch.randint(0, 2 * p + 1, (b, 1), device=device, generator=generator)[:, 0].tolist()
        return oy, ox

    def _crop(self, images: Tensor, oy: list[int], ox: list[int]) -> Tensor:
        b, h, w, _ = images.shape
        padded = replicate_pad(images, self.max_shift_px)
        out = torch.empty_like(images, memory_format=torch.contiguous_format)
        for i in range(b):
            out[i] = padded[i, oy[i] : oy[i] + h, ox[i] : ox[i] + w]
        return out

    def _jitter_factors(self, b: int, device: torch.device, generator: torch.Generator | None) -> tuple[Tensor, Tensor]:
        """The jitter's draws for b images: (contrast, brightness), each (b, 1, 1, 1)."""
        j = self.color_jitter
        contrast = torch.empty(b, 1, 1, 1, device=device).uniform_(1 - j, 1 + j, generator=generator)
        brightness = torch.empty(b, 1, 1, 1, device=device).uniform_(1 - j, 1 + j, generator=generator)
        return contrast, brightness


def _jitter(images: Tensor, contrast: Tensor, brightness: Tensor) -> Tensor:
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    # (((x - mean) * contrast + mean) * brightness).clamp(0, 1), one new tensor instead of five
    return images.sub(mean).mul_(contrast).add_(mean).mul_(brightness).clamp_(0.0, 1.0)


def chunks(n: int, size: int) -> list[tuple[int, int]]:
    """[start, stop) pieces of range(n), each `size` long but the last, which takes the remainder
    (size .. 2 * size - 1): no piece is smaller than `size` unless n is. A batch of one image reduces
    differently from a batch of many (the CPU kernels split a lone sample's sums across threads), so
    `size` >= 2 keeps pieces bit-equal to the whole batch; tests/policies/test_image_augmentation.py."""
    if size < 1:
        raise ValueError(f"chunk size {size} must be >= 1")
    if n <= size:
        return [(0, n)]
    stops = list(range(size, n - size + 1, size)) + [n]
    return list(zip([0, *stops[:-1]], stops, strict=True))


def replicate_pad(images: Tensor, p: int) -> Tensor:
    """(B, H, W, C) -> (B, H + 2p, W + 2p, C), the border rows and columns repeated p times."""
    rows = torch.cat([images[:, :1].expand(-1, p, -1, -1), images, images[:, -1:].expand(-1, p, -1, -1)], dim=1)
    return torch.cat([rows[:, :, :1].expand(-1, -1, p, -1), rows, rows[:, :, -1:].expand(-1, -1, p, -1)], dim=2)


class CameraEncoder(nn.Module):
    """Patchify stem (4x4, stride 4) -> 3x3 stride-2 convs -> pooling to a token grid -> projection + position.

    (B, 3, H, W) float in [0, 1] -> (B, grid_h * grid_w, dim) image tokens. At 96x128 the default
    channels [32, 64, 64] give a 6x8 map before pooling; the stem keeps one-core inference near 1 ms.
    """

    def __init__(self, channels: Sequence[int], token_grid: Sequence[int], dim: int, keypoints: int = 0) -> None:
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
        self.keypoints = SpatialSoftmax(c_in, keypoints, dim) if keypoints > 0 else None

    @property
    def n_tokens(self) -> int:
        return self.position_embedding.shape[1] + (self.keypoints is not None)

    def forward(self, images: Tensor) -> Tensor:
        """images: (B, 3, H, W) float in [0, 1] -> (B, n_tokens, dim)."""
        maps = self.backbone(images * 2.0 - 1.0)  # (B, C, h, w): 6 x 8 at 96 x 128
        tokens = self.proj(self.pool(maps).flatten(2).transpose(1, 2)) + self.position_embedding  # (B, gh * gw, dim)
        if self.keypoints is None:
            return tokens
        return torch.cat([tokens, self.keypoints(maps)], dim=1)


class SpatialSoftmax(nn.Module):
    """K learned keypoints of a feature map as one token: a 1x1 conv scores every cell for each keypoint,
    a softmax over the cells (learned temperature) weighs the cells' image coordinates, and the K expected
    (x, y) in [-1, 1] are projected to a token (Levine et al. 2016, "deep spatial autoencoders").

    Why: average pooling to a 2 x 3 grid keeps *what* is in a sixth of the image but not *where* inside it,
    to within a cell (~5 cm of the table at the scene cameras), and a translation-equivariant CNN cannot
    write the position into its channels. Reaching for an object needs where; the expectation reads it
    to a fraction of a cell. (B, C, h, w) -> (B, 1, dim)."""

    def __init__(self, channels: int, keypoints: int, dim: int) -> None:
        super().__init__()
        self.score = nn.Conv2d(channels, keypoints, kernel_size=1)
        self.log_temperature = nn.Parameter(torch.zeros(()))
        self.proj = nn.Linear(2 * keypoints, dim)
        self.embedding = nn.Parameter(torch.randn(1, 1, dim) * 0.02)

    def expected_xy(self, maps: Tensor) -> Tensor:
        """(B, C, h, w) -> (B, K, 2): each keypoint's expected (x, y), image coordinates in [-1, 1]."""
        b, _, h, w = maps.shape
        weights = torch.softmax(self.score(maps).flatten(2) / self.log_temperature.exp(), dim=-1)  # (B, K, h w)
        ys = torch.linspace(-1.0, 1.0, h, device=maps.device, dtype=weights.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=maps.device, dtype=weights.dtype)
        grid = torch.stack(torch.meshgrid(xs, ys, indexing="xy"), dim=-1).reshape(h * w, 2)  # (h w, 2): (x, y)
        return weights @ grid

    def forward(self, maps: Tensor) -> Tensor:
        return self.proj(self.expected_xy(maps).flatten(1)).unsqueeze(1) + self.embedding


def _groups(channels: int) -> int:
    for g in (8, 4, 2):
        if channels % g == 0:
            return g
    return 1

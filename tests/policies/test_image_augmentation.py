"""The training-time image augmentation: the fast shift and jitter equal the per-pixel formulation they replaced."""

import pytest
import torch
from torch import nn

from pipeline.policies.dexvla.vision import ImageAugmentation, chunks


def _reference(images: torch.Tensor, p: int, j: float, generator: torch.Generator) -> torch.Tensor:
    """DrQ's shift as a per-pixel gather on the edge-padded batch, then brightness/contrast jitter (the
    implementation the token caches of every trained model were built with)."""
    b, _, h, w = images.shape
    padded = nn.functional.pad(images, (p, p, p, p), mode="replicate").permute(0, 2, 3, 1)
    oy = torch.randint(0, 2 * p + 1, (b, 1), generator=generator)
    ox = torch.randint(0, 2 * p + 1, (b, 1), generator=generator)
    rows = (oy + torch.arange(h))[:, :, None]
    cols = (ox + torch.arange(w))[:, None, :]
    images = padded[torch.arange(b)[:, None, None], rows, cols].permute(0, 3, 1, 2)
    contrast = torch.empty(b, 1, 1, 1).uniform_(1 - j, 1 + j, generator=generator)
    brightness = torch.empty(b, 1, 1, 1).uniform_(1 - j, 1 + j, generator=generator)
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    return (((images - mean) * contrast + mean) * brightness).clamp(0.0, 1.0)


def test_shift_and_jitter_equal_the_per_pixel_reference_bit_for_bit():
    frames = torch.randint(0, 256, (9, 24, 32, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(0))
    images = frames.permute(0, 3, 1, 2).float() / 255
    aug = ImageAugmentation(4, 0.1).train()
    for seed in range(3):
        expected = _reference(images, 4, 0.1, torch.Generator().manual_seed(seed))
        got = aug(images, torch.Generator().manual_seed(seed))
        from_bytes = aug.augment_frames(frames, torch.Generator().manual_seed(seed))
        assert torch.equal(got, expected) and torch.equal(from_bytes, expected)
        assert got.stride() == expected.stride() == from_bytes.stride()  # same layout: the encoder's sums round alike
    assert not torch.equal(expected, images)


def test_the_shift_replicates_edges_and_moves_the_image():
    aug = ImageAugmentation(2, 0.0).train()
    image = torch.arange(1, 13, dtype=torch.float32).view(1, 1, 3, 4).expand(1, 3, 3, 4).contiguous()
    seen = set()
    for seed in range(300):
        out = aug(image, torch.Generator().manual_seed(seed))
        assert out.shape == image.shape and set(out.unique().tolist()) <= set(range(1, 13))
        seen.add(tuple(out[0, 0].flatten().tolist()))
    assert tuple(image[0, 0].flatten().tolist()) in seen and len(seen) == 25  # every (dy, dx) in [-2, 2]^2
    assert torch.equal(aug.eval()(image), image)  # evaluation sees the image as recorded


def test_chunks_cover_the_batch_and_never_leave_a_small_piece():
    for n in (0, 1, 5, 31, 32, 33, 63, 64, 65, 255, 256, 257, 300):
        pieces = chunks(n, 32)
        assert pieces[0][0] == 0 and pieces[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:]))  # contiguous, in order
        assert all(32 <= stop - start < 64 for start, stop in pieces) or (len(pieces) == 1 and n < 64)
    with pytest.raises(ValueError, match="chunk size"):
        chunks(10, 0)


@pytest.mark.parametrize("threads", [1, 2])
def test_augmenting_in_chunks_is_the_whole_batchs_augmentation(threads):
    """The pieces joined equal `augment_frames` on the whole batch bit for bit, and leave the generator
    where it does: the token cache's tokens do not depend on the chunk size."""
    frames = torch.randint(0, 256, (70, 24, 32, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(1))
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for p, j in ((4, 0.1), (0, 0.1), (3, 0.0)):
            aug = ImageAugmentation(p, j).train()
            whole_gen, chunk_gen = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
            whole = aug.augment_frames(frames, whole_gen)
            for size in (2, 16, 32):
                pieces = list(aug.augment_frame_chunks(frames, chunk_gen, size))
                assert [len(x) for x in pieces] == [b - a for a, b in chunks(70, size)]
                assert torch.equal(torch.cat(pieces), whole)
                assert torch.equal(chunk_gen.get_state(), whole_gen.get_state())
                chunk_gen.manual_seed(5)
    finally:
        torch.set_num_threads(before)

"""The image-token cache: built in encoder-sized pieces, its tokens are those of whole augmentation batches."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.policies.dexvla import token_cache
from pipeline.policies.dexvla.vision import CameraEncoder, ImageAugmentation


def _reference(encoder: CameraEncoder, rows: np.ndarray, augmentation: ImageAugmentation, views: int, seed: int) -> np.ndarray:
    """The cache as built before pieces: every BATCH frames encoded at once, view 0 as recorded."""
    generator = torch.Generator().manual_seed(seed)
    out = []
    with torch.no_grad():
        for start in range(0, len(rows), token_cache.BATCH):
            frames = torch.from_numpy(np.array(rows[start : start + token_cache.BATCH]))
            images = frames.permute(0, 3, 1, 2).float() / 255
            out.append(np.stack([encoder(images if v == 0 else augmentation.augment_frames(frames, generator)).numpy()
                                 for v in range(views)], axis=1))  # fmt: skip
    return np.concatenate(out)


@pytest.mark.parametrize("threads", [1, 2])
def test_tokens_equal_whole_batch_encoding_bit_for_bit(tmp_path, threads):
    torch.manual_seed(0)
    encoder = CameraEncoder([32, 64, 64], [2, 3], 32).eval()  # the default widths, at the default image size
    augmentation = ImageAugmentation(2, 0.1)
    n = token_cache.BATCH + 45  # a second round of draws, whose last piece takes the remainder
    rows = np.random.default_rng(0).integers(0, 256, (n, 96, 128, 3), dtype=np.uint8)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        expected = _reference(encoder, rows, augmentation.train(), 3, seed=11)
        got = token_cache.cached_tokens({"observation.images.wrist": encoder}, {"observation.images.wrist": rows},
                                        tmp_path, augmentation, views=3, seed=11, progress=False)  # fmt: skip
    finally:
        torch.set_num_threads(before)
    tokens = np.asarray(got["observation.images.wrist"])
    assert tokens.shape == (n, 3, 6, 32)
    assert tokens.tobytes() == expected.tobytes()
    assert not np.array_equal(tokens[:, 0], tokens[:, 1])  # the augmented views differ from the recorded one

"""Image tokens of a frozen camera encoder, computed once per dataset version x encoder weights, memory-mapped.

SFT with `freeze_vision` never back-propagates into the camera encoders, so their output for a
frame never changes during a run: each frame's tokens are computed once, here, and the trainer
reads them instead of the images. Random shift and colour jitter act on pixels, before the encoder;
with tokens cached they would be lost, so `views` copies are cached per frame: view 0 is the
recorded frame (validation and rollouts see it), views 1.. are the training augmentation drawn
once, from the seed. Each training sample reads one view at random.

Files: `<frame cache folder>/tokens/<camera>-<encoder digest[:16]>-v<views>-s<seed>.f32` (rows
(total_frames, views, n_tokens, dim) float32) and a `.json` beside it, written last. The frame
cache folder is already one per dataset version; the encoder digest hashes the encoder's tensors.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .vision import CameraEncoder, ImageAugmentation, chunks

FORMAT = 1
BATCH = 256  # frames per round of augmentation draws (part of what the tokens are: do not change)
CHUNK = 32  # frames per encoder call: 1.5x faster than 256 at once (cache-sized tensors), the same tokens


def encoder_digest(encoder: nn.Module) -> str:
    """sha256 over the names, shapes, dtypes and bytes of every tensor of `encoder`'s state dict."""
    digest = hashlib.sha256(f"dexvla tokens v{FORMAT}".encode())
    for name, tensor in sorted(encoder.state_dict().items()):
        t = tensor.detach().cpu().contiguous()
        digest.update(f"{name}:{tuple(t.shape)}:{t.dtype}".encode())
        digest.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return digest.hexdigest()


@torch.no_grad()
def cached_tokens(
    encoders: Mapping[str, CameraEncoder],
    frames: Mapping[str, np.ndarray],
    folder: str | Path,
    augmentation: ImageAugmentation,
    views: int,
    seed: int,
    progress: bool = True,
) -> dict[str, np.memmap]:
    """Camera key -> (total_frames, views, n_tokens, dim) float32 tokens, built where missing.

    encoders: camera key -> its (frozen) encoder; frames: camera key -> (total_frames, H, W, 3) uint8.
    """
    from tqdm.auto import tqdm

    if views < 1:
        raise ValueError(f"views={views} must be >= 1 (view 0 is the recorded frame)")
    out_dir = Path(folder) / "tokens"
    out_dir.mkdir(parents=True, exist_ok=True)
    result: dict[str, np.memmap] = {}
    for key, encoder in encoders.items():
        rows = frames[key]
        name = f"{key.rsplit('.', 1)[-1]}-{encoder_digest(encoder)[:16]}-v{views}-s{seed}"
        path, manifest_path = out_dir / f"{name}.f32", out_dir / f"{name}.json"
        shape = (len(rows), views, encoder.n_tokens, encoder.position_embedding.shape[-1])
        if not (manifest_path.is_file() and path.is_file() and json.loads(manifest_path.read_text()).get("shape") == list(shape)):
            _build(encoder, rows, path, shape, augmentation, seed, progress, tqdm, key)
            manifest = {"format": FORMAT, "camera": key, "shape": list(shape), "views": views, "seed": seed}
            manifest_path.with_suffix(".tmp").write_text(json.dumps(manifest, indent=2) + "\n")
            os.replace(manifest_path.with_suffix(".tmp"), manifest_path)
        result[key] = np.memmap(path, dtype=np.float32, mode="r", shape=shape)
    return result


def _build(
    encoder: CameraEncoder, rows: np.ndarray, path: Path, shape: tuple[int, ...], augmentation: ImageAugmentation,
    seed: int, progress: bool, tqdm: type, key: str,
) -> None:  # fmt: skip
    was_training = encoder.training
    encoder.eval()
    augment = ImageAugmentation(augmentation.max_shift_px, augmentation.color_jitter).train()
    generator = torch.Generator().manual_seed(seed)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    out = np.memmap(tmp, dtype=np.float32, mode="w+", shape=shape)
    try:
        bar = tqdm(total=shape[0] * shape[1], desc=f"image tokens {key.rsplit('.', 1)[-1]}", unit="frame", disable=not progress)
        for start in range(0, shape[0], BATCH):
            frames = torch.from_numpy(np.array(rows[start : start + BATCH]))
            pieces = chunks(len(frames), CHUNK)
            for view in range(shape[1]):
                # view 0 as recorded; every augmented view's draws are made per BATCH frames, as always
                recorded = (frames[a:b].permute(0, 3, 1, 2).float() / 255 for a, b in pieces)
                images = augment.augment_frame_chunks(frames, generator, CHUNK) if view else recorded
                for (a, b), x in zip(pieces, images, strict=True):
                    out[start + a : start + b, view] = encoder(x).numpy()
                bar.update(len(frames))
        bar.close()
        out.flush()
        del out
        os.replace(tmp, path)
    finally:
        encoder.train(was_training)
        if tmp.exists():
            tmp.unlink()

"""The offline path of the tactile latents: a hand dataset plus `observation.tactile.latent`, as a derived dataset.

The latents come from `TactileLatentStep.latents` (pipeline/policies/tactile_features.py), the call a
rollout's preprocessor makes, and the dataset is written by `pipeline.data.derive`: the source's
columns unchanged, its videos hard-linked, the card recording the source and the autoencoder's sha256.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pipeline.data.derive import derive_dataset, read_schema
from pipeline.data.lerobot_writer import DATASET_META
from pipeline.errors import DatasetError
from pipeline.paths import DatasetPaths
from pipeline.policies.tactile_features import FEATURISER_VERSION, TactileLatentStep, latent_feature


def featurise_dataset(
    source: DatasetPaths, out: DatasetPaths, checkpoint: str | Path, fingers: tuple[str, ...] | list[str], card_info: dict[str, Any],
    *, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """`source` (any project hand dataset with raw taxels) plus `observation.tactile.latent` from the
    autoencoder at `checkpoint`, written as the derived dataset `out`; returns its validation summary and
    timings, with the autoencoder's identity under `tactile_ae`."""
    step = TactileLatentStep.from_checkpoint(checkpoint)
    raw = read_schema(source.root)[step.raw_key]
    if raw.shape != (len(fingers), *step.map_shape):
        raise DatasetError(
            f"{source.root}: '{step.raw_key}' is {raw.shape} per frame; the autoencoder {checkpoint} and a hand with "
            f"fingertips {list(fingers)} read {(len(fingers), *step.map_shape)}"
        )
    ae = {"checkpoint": str(checkpoint), "sha256": step.checkpoint_sha256, "featuriser": f"{TactileLatentStep.__module__} v{FEATURISER_VERSION}"}
    summary = derive_dataset(
        source, out, name=Path(out.root).name, added=[latent_feature(fingers, step)], inputs=[step.raw_key],
        compute=lambda cols: {step.latent_key: step.latents(cols[step.raw_key])},
        card_info={**card_info, "tactile_ae": ae}, progress=progress,
    )  # fmt: skip
    return {**summary, "tactile_ae": ae}


def featurised_with(root: str | Path) -> str | None:
    """The sha256 of the autoencoder whose latents a dataset holds (as `featurise_dataset` recorded it), or
    None for a dataset it did not write. A trainer compares it with its `TactileLatentStep.checkpoint_sha256`
    before saving the step with a policy, so a checkpoint never pairs latents of one AE with another."""
    path = Path(root) / DATASET_META
    try:
        meta = json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError) as e:
        raise DatasetError(f"{path}: not a dexcopilot dataset's metadata ({type(e).__name__}); run the stage that writes it") from None
    return (meta.get("card_info") or {}).get("tactile_ae", {}).get("sha256")

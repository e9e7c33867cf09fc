"""Render the three camera views of a default scene to a PNG: python -m pipeline.sim.views [out.png]."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image

from pipeline.config import ObjectsConfig, SimConfig, replace
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import Catalog, make_catalog


def render_views(out: Path, size: tuple[int, int] = (240, 320)) -> Path:
    """Arm mode and handheld mode, clutter scene, all three cameras side by side."""
    sim = replace(SimConfig(), render=True, image_height=size[0], image_width=size[1])
    catalog = Catalog(make_catalog(ObjectsConfig(), seed=0))
    rows = []
    for mode in ("arm", "handheld"):
        env = DexEnv(sim, catalog, EnvOptions(mode=mode, scene="pick_place", n_objects=3, split="arm_train"))
        obs, _ = env.reset(seed=0)
        rows.append(np.concatenate([obs[f"image_{c}"] for c in sim.cameras], axis=1))
        env.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out


if __name__ == "__main__":
    print(render_views(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/world_views.png")))

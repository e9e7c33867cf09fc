"""Offscreen rendering of the scene and wrist cameras (MUJOCO_GL=egl by default; see pipeline/__init__)."""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.errors import UnknownNameError


class CameraRig:
    """One renderer shared by the named cameras; images (H, W, 3) uint8."""

    def __init__(self, model: mujoco.MjModel, cameras: tuple[str, ...], height: int, width: int, shadows: bool = False) -> None:
        known = [model.camera(i).name for i in range(model.ncam)]
        for cam in cameras:
            if cam not in known:
                raise UnknownNameError("camera", cam, known)
        self.cameras = cameras
        self.shape = (height, width, 3)
        self._renderer = mujoco.Renderer(model, height, width)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    def render(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        out = {}
        for cam in self.cameras:
            self._renderer.update_scene(data, camera=cam)
            out[cam] = self._renderer.render().copy()
        return out

    def blank(self) -> dict[str, np.ndarray]:
        return {cam: np.zeros(self.shape, dtype=np.uint8) for cam in self.cameras}

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None  # type: ignore[assignment]

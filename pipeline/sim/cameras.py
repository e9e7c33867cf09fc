"""Offscreen rendering of the scene and wrist cameras (MUJOCO_GL=egl by default; see pipeline/__init__)."""

from __future__ import annotations

import mujoco
import numpy as np

from pipeline.errors import UnknownNameError

SCENE_GEOMS = 1000  # the renderer's scene buffer, at least (MuJoCo's default 10,000 costs ~60 ms to allocate per renderer)


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int, max_geom: int = 10_000, shadows: bool = False) -> mujoco.Renderer:
    """A `mujoco.Renderer` with shadows on or off. Off, it is made without a shadow map: MuJoCo's
    context allocates a `quality.shadowsize`^2 depth texture (4096^2 by default), ~50 of the ~60 ms a
    renderer takes to make in software GL, which nothing reads when shadows are off (the model's
    setting is restored at once; the images are the same, tests/sim/test_env.py)."""
    quality = model.vis.quality
    shadowsize = quality.shadowsize
    if not shadows:
        quality.shadowsize = 0
    try:
        renderer = mujoco.Renderer(model, height, width, max_geom=max_geom)
    finally:
        quality.shadowsize = shadowsize
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
    return renderer


class CameraRig:
    """One renderer shared by the named cameras; images (H, W, 3) uint8.

    The renderer (a GL context, the model's textures, a scene buffer) is made on the first `render`,
    so a scene that is built and never looked at (a rollout's probe reset, an episode whose policy
    reads no image) costs nothing. The scene buffer holds every model geom with room to spare
    (decorations are off), and without shadows no shadow map is allocated (`offscreen_renderer`):
    the images equal those of MuJoCo's default renderer.
    """

    def __init__(self, model: mujoco.MjModel, cameras: tuple[str, ...], height: int, width: int, shadows: bool = False) -> None:
        known = [model.camera(i).name for i in range(model.ncam)]
        for cam in cameras:
            if cam not in known:
                raise UnknownNameError("camera", cam, known)
        self.cameras = cameras
        self.shape = (height, width, 3)
        self._model, self._shadows = model, shadows
        self._renderer: mujoco.Renderer | None = None

    def _make_renderer(self) -> mujoco.Renderer:
        renderer = offscreen_renderer(self._model, *self.shape[:2], max_geom=max(SCENE_GEOMS, 2 * self._model.ngeom), shadows=self._shadows)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return renderer

    def render(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        if self._renderer is None:
            self._renderer = self._make_renderer()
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


def project(model: mujoco.MjModel, data: mujoco.MjData, camera: str, points: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Where world points land in a camera's (height, width) image, by MuJoCo's pinhole model.

    points (N, 3) m -> (N, 2) normalised image coordinates (x right, y up; 0 at the image centre,
    +-1 at its edges, beyond 1 outside) and (N,) depth along the optical axis, m (<= 0: behind the
    camera, where the coordinates mean nothing). Uses the camera pose of the last mj_forward/mj_step.
    """
    cam = model.camera(camera).id
    local = (np.atleast_2d(points) - data.cam_xpos[cam]) @ data.cam_xmat[cam].reshape(3, 3)  # camera frame, looks along -z
    depth = -local[:, 2]
    half_h = np.tan(np.radians(model.cam_fovy[cam]) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = local[:, :2] / depth[:, None] / np.array([half_h * width / height, half_h])
    return xy, depth


class SegmentationRig:
    """Which pixels of a camera's image show a given body (MuJoCo's segmentation rendering)."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int) -> None:
        self.model = model
        self._renderer = offscreen_renderer(model, height, width)  # segmentation draws no shadows
        self._renderer.enable_segmentation_rendering()

    def mask(self, data: mujoco.MjData, camera: str, body: str) -> np.ndarray:
        """(H, W) bool: pixels where one of `body`'s geoms is the nearest surface (occlusion included)."""
        self._renderer.update_scene(data, camera=camera)
        seg = self._renderer.render()  # (H, W, 2): object id, object type
        geoms = np.flatnonzero(self.model.geom_bodyid == self.model.body(body).id)
        return np.isin(seg[..., 0], geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None  # type: ignore[assignment]

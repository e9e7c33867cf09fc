"""The same three cameras in the PyBullet twin (poses and fields of view from pipeline/sim), drawn by
Bullet's CPU TinyRenderer: other shading, no shadows; images (H, W, 3) uint8 as CameraRig's. Where no
body is drawn (the segmentation mask's -1) the image has MuJoCo's background, black, not
TinyRenderer's white: the renderers still differ in shading and lighting, not in an empty sky."""

from __future__ import annotations

import numpy as np
import pybullet as pb

from pipeline.crosssim.world import BulletWorld
from pipeline.errors import UnknownNameError
from pipeline.sim.hand import BASE_BODY, WRIST_CAMERA, WRIST_CAMERA_FOVY_DEG, hand_spec, look_at_quat, wrist_camera_pose
from pipeline.sim.physics import matrix_from_quat
from pipeline.sim.world import SCENE_CAMERAS

NEAR_M, FAR_M = 0.01, 5.0
BACKGROUND_RGB = (0, 0, 0)  # MuJoCo's, with no skybox in the scene


def view_matrix(eye: np.ndarray, R: np.ndarray) -> list[float]:
    """Column-major OpenGL view matrix of a camera at `eye` with MuJoCo/OpenGL axes R (looks along -z)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R.T, -R.T @ eye
    return T.T.reshape(-1).tolist()


class BulletCameraRig:
    def __init__(self, world: BulletWorld, hand: str, cameras: tuple[str, ...], height: int, width: int) -> None:
        known = [*SCENE_CAMERAS, WRIST_CAMERA]
        for cam in cameras:
            if cam not in known:
                raise UnknownNameError("camera", cam, known)
        self.world, self.cameras, self.shape = world, cameras, (height, width, 3)
        self.wrist = wrist_camera_pose(hand_spec(hand))
        self.fixed = {n: (np.asarray(c["eye"], float), matrix_from_quat(look_at_quat(c["eye"], c["target"])), c["fovy"]) for n, c in SCENE_CAMERAS.items()}

    def pose(self, cam: str) -> tuple[np.ndarray, np.ndarray, float]:
        """(eye (3,), R (3, 3), fovy deg) of a camera now."""
        if cam != WRIST_CAMERA:
            return self.fixed[cam]
        pos, quat = self.world.link_pose(BASE_BODY)
        Rb = matrix_from_quat(quat)
        eye, q = self.wrist
        return pos + Rb @ eye, Rb @ matrix_from_quat(q), WRIST_CAMERA_FOVY_DEG

    def render(self) -> dict[str, np.ndarray]:
        h, w, _ = self.shape
        out = {}
        for cam in self.cameras:
            eye, R, fovy = self.pose(cam)
            proj = self.world.client.computeProjectionMatrixFOV(fovy, w / h, NEAR_M, FAR_M)
            _, _, rgba, _, seg = self.world.client.getCameraImage(w, h, view_matrix(eye, R), proj, renderer=pb.ER_TINY_RENDERER)
            img = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[..., :3].copy()
            img[np.asarray(seg).reshape(h, w) < 0] = BACKGROUND_RGB
            out[cam] = img
        return out

    def blank(self) -> dict[str, np.ndarray]:
        return {cam: np.zeros(self.shape, dtype=np.uint8) for cam in self.cameras}

    def close(self) -> None:
        pass

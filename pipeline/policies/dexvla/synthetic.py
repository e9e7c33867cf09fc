"""Small synthetic LeRobot datasets in the project's data contract, for the policy's tests and benchmark.

They exercise every input DexVLA reads without the simulator: a reach-then-grasp episode where the
arm moves towards a target, the fingers close once it is reached and fingertip forces rise on contact.
Joint names are stand-ins with the contract's `arm.` / `hand.` prefixes (only the prefixes matter here).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from pipeline.data.hf_features import linear_features
from pipeline.data.schema import ACTION, OBS_STATE, OBS_TACTILE_FORCE, OBS_TACTILE_LATENT, OBS_TACTILE_RAW

from .features import camera_key

ARM_NAMES = tuple(
    f"arm.{j}" for j in ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
)
HAND_NAMES = tuple(
    f"hand.{j}"
    for j in (
        "thumb_rot",
        "thumb_mcp",
        "thumb_ip",
        "index_abd",
        "index_mcp",
        "index_pip",
        "middle_mcp",
        "middle_pip",
        "ring_mcp",
        "ring_pip",
        "little_mcp",
        "little_pip",
    )
)
TASKS = ("pick up the red mug", "grasp the blue bottle", "pick up the yellow banana and place it in the bin")


def features(
    arm: bool,
    cameras: Sequence[str],
    image_hw: tuple[int, int],
    tactile: bool = True,
    tactile_raw: bool = True,
    latent_dim: int = 128,
) -> dict[str, dict]:
    """LeRobot feature spec: arm-hand (state/action 18) or hand-only (12), cameras, tactile force/latent/raw."""
    names = list(ARM_NAMES + HAND_NAMES) if arm else list(HAND_NAMES)
    spec: dict[str, dict] = {
        OBS_STATE: {"dtype": "float32", "shape": (len(names),), "names": names},
        ACTION: {"dtype": "float32", "shape": (len(names),), "names": names},
    }
    for cam in cameras:
        spec[camera_key(cam)] = {
            "dtype": "image",
            "shape": (*image_hw, 3),
            "names": ["height", "width", "channels"],
        }
    if tactile:
        spec[OBS_TACTILE_FORCE] = {"dtype": "float32", "shape": (5, 3), "names": None}
        spec[OBS_TACTILE_LATENT] = {"dtype": "float32", "shape": (5, latent_dim), "names": None}
        if tactile_raw:
            spec[OBS_TACTILE_RAW] = {"dtype": "float32", "shape": (5, 10, 12, 3), "names": None}
    return spec


def _render(hw: tuple[int, int], target: np.ndarray, reach: float, cam: int) -> np.ndarray:
    """(H, W, 3) uint8: grey table, a coloured target square, and a dark 'hand' square moving towards it."""
    h, w = hw
    img = np.full((h, w, 3), 90 + 20 * cam, dtype=np.uint8)
    size = max(2, h // 6)
    ty, tx = int(target[0] * (h - size)), int(target[1] * (w - size))
    img[ty : ty + size, tx : tx + size] = (200, 40 + 60 * cam, 40)
    hy, hx = int(reach * ty), int(reach * tx)
    img[hy : hy + size, hx : hx + size] = (20, 20, 20)
    return img


def _joints(t: int, reach_t: int, length: int, arm_goal: np.ndarray, closure: float) -> np.ndarray:
    """Arm joints move to the goal until `reach_t`, then the hand closes: (n_arm + 12,) float32."""
    reach = min(t, reach_t) / reach_t
    grasp = max(0, t - reach_t) / max(1, length - reach_t)
    return np.concatenate([reach * arm_goal, closure * grasp * np.ones(len(HAND_NAMES))]).astype(np.float32)


def episodes(
    n_episodes: int, episode_length: int, arm: bool, cameras: Sequence[str], image_hw: tuple[int, int],
    tactile: bool = True, tactile_raw: bool = True, seed: int = 0,
) -> Iterator[tuple[str, dict[str, np.ndarray]]]:  # fmt: skip
    """(task, feature key -> (T, *shape) arrays) per reach-then-grasp episode, in the contract of `features`."""
    gen = np.random.default_rng(seed)
    mixing = gen.normal(size=(3, 128)).astype(np.float32)  # a fixed 'autoencoder' from force to latent
    n_arm = len(ARM_NAMES) if arm else 0
    for ep in range(n_episodes):
        target = gen.uniform(0.1, 0.9, size=2)
        arm_goal = gen.uniform(-1.0, 1.0, size=n_arm)
        closure = gen.uniform(0.6, 1.2)
        reach_t = episode_length // 2
        rows: list[dict[str, np.ndarray]] = []
        for t in range(episode_length):
            contact = max(0, t - reach_t - 2) / episode_length
            force = np.zeros((5, 3), dtype=np.float32)
            force[:, 2] = 8.0 * contact * gen.uniform(0.8, 1.2, size=5)
            force[:, :2] = gen.normal(scale=0.1 * contact, size=(5, 2))
            frame = {
                OBS_STATE: _joints(t, reach_t, episode_length, arm_goal, closure)
                + gen.normal(scale=0.01, size=n_arm + len(HAND_NAMES)).astype(np.float32),
                ACTION: _joints(t + 1, reach_t, episode_length, arm_goal, closure),
            }
            for i, cam in enumerate(cameras):
                frame[camera_key(cam)] = _render(image_hw, target, min(t, reach_t) / reach_t, i)
            if tactile:
                frame[OBS_TACTILE_FORCE] = force
                frame[OBS_TACTILE_LATENT] = np.tanh(force @ mixing).astype(np.float32)
            if tactile and tactile_raw:
                frame[OBS_TACTILE_RAW] = np.broadcast_to(
                    force[:, None, None, :] / 120.0, (5, 10, 12, 3)
                ).astype(np.float32)
            rows.append(frame)
        yield TASKS[ep % len(TASKS)], {k: np.stack([r[k] for r in rows]) for k in rows[0]}


@linear_features()
def build(
    root: str | Path,
    *,
    repo_id: str = "synthetic/dexvla",
    n_episodes: int = 6,
    episode_length: int = 24,
    arm: bool = True,
    cameras: Sequence[str] = ("wrist",),
    image_hw: tuple[int, int] = (24, 32),
    tactile: bool = True,
    tactile_raw: bool = True,
    seed: int = 0,
) -> LeRobotDataset:
    """Write and finalise a reach-then-grasp dataset at `root` (images in parquet); return it reopened for reading.

    `tactile_raw=False` leaves out the (5, 10, 12, 3) taxels, which the policy never reads but which
    LeRobot decodes for every row of an action chunk (about 20 ms a sample here).
    """
    spec = features(arm, cameras, image_hw, tactile, tactile_raw)
    ds = LeRobotDataset.create(
        repo_id, root=root, fps=30, features=spec, use_videos=False, video_backend="pyav"
    )
    for task, frames in episodes(n_episodes, episode_length, arm, cameras, image_hw, tactile, tactile_raw, seed):
        for t in range(len(frames[ACTION])):
            ds.add_frame({**{k: v[t] for k, v in frames.items()}, "task": task})
        ds.save_episode()
    ds.finalize()
    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


@linear_features()
def build_video(
    root: str | Path,
    *,
    repo_id: str = "synthetic/dexvla_video",
    n_episodes: int = 6,
    episode_length: int = 24,
    arm: bool = True,
    cameras: Sequence[str] = ("wrist",),
    image_hw: tuple[int, int] = (24, 32),
    seed: int = 0,
) -> LeRobotDataset:
    """The same episodes with video cameras, force and latent tactile, staged and written by the project's
    own writer (`pipeline.data.lerobot_writer`, as every collection stage writes its dataset); reopened."""
    from pipeline.data.episodes import EpisodeMeta, EpisodeStore
    from pipeline.data.lerobot_writer import write_lerobot_dataset
    from pipeline.data.schema import DatasetSchema, FeatureSpec, camera_feature

    spec = features(arm, (), image_hw, tactile=True, tactile_raw=False)
    units = {OBS_STATE: "rad", ACTION: "rad", OBS_TACTILE_FORCE: "N", OBS_TACTILE_LATENT: "1"}
    schema = DatasetSchema(
        name="synthetic_dexvla",
        version=1,
        features=(
            *(FeatureSpec(k, v["dtype"], tuple(v["shape"]), None if v["names"] is None else tuple(v["names"]), units[k], k)
              for k, v in spec.items()),
            *(camera_feature(c, *image_hw, video=True) for c in cameras),
        ),
    )  # fmt: skip
    root = Path(root)
    store = EpisodeStore(root.with_name(f".{root.name}.staged"), schema)
    data = episodes(n_episodes, episode_length, arm, cameras, image_hw, tactile=True, tactile_raw=False, seed=seed)
    for i, (task, frames) in enumerate(data):
        store.put(EpisodeMeta(i, "controller", task, "synthetic", seed, True), frames, overwrite=True)
    write_lerobot_dataset(store, root, repo_id, schema, card_info={"description": "synthetic DexVLA benchmark data", "simulated": False}, progress=False)
    shutil.rmtree(store.root)
    return LeRobotDataset(repo_id, root=root, video_backend="pyav")

"""Shared fixtures: offline LeRobot, small synthetic datasets, and DexVLA configs at test size."""

from __future__ import annotations

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")

from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import pytest  # noqa: E402
import torch  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from pipeline.policies.dexvla import DexVLAConfig, synthetic  # noqa: E402

# One thread: on a shared 2-core machine, two OpenMP threads contend and run tens of times slower.
torch.set_num_threads(1)

TINY: dict[str, Any] = dict(
    device="cpu",
    dim_model=32,
    n_heads=2,
    n_trunk_layers=1,
    dim_feedforward=64,
    dim_expert=32,
    n_expert_layers=1,
    expert_dim_feedforward=64,
    enhancement_hidden_dim=32,
    tactile_gate_hidden_dim=16,
    vision_channels=[8, 16],
    vision_token_grid=[1, 2],
    chunk_size=6,
    n_action_steps=3,
    num_inference_steps=4,
    tokenizer_max_length=12,
    dropout=0.0,
)


@pytest.fixture(scope="session", autouse=True)
def frame_cache_dir(tmp_path_factory: pytest.TempPathFactory):
    """pipeline.policies.train caches decoded frames; keep the tests' caches out of ~/.cache."""
    with pytest.MonkeyPatch.context() as mp:
        path = tmp_path_factory.mktemp("cache")
        mp.setenv("DEXCOPILOT_CACHE_DIR", str(path))
        yield path


@pytest.fixture
def tiny() -> Callable[..., DexVLAConfig]:
    """DexVLAConfig at test size; keyword overrides win."""

    def make(**overrides: Any) -> DexVLAConfig:
        return DexVLAConfig(**{**TINY, **overrides})

    return make


@pytest.fixture(scope="session")
def armhand_dataset(tmp_path_factory: pytest.TempPathFactory) -> LeRobotDataset:
    """Arm-hand: state/action 18 (arm.* then hand.*), wrist + scene_left cameras, tactile force, latent and
    raw taxels (which the policy must not read); 6 episodes x 24 frames."""
    root = tmp_path_factory.mktemp("ds") / "armhand"
    return synthetic.build(
        root, repo_id="synthetic/armhand", cameras=("wrist", "scene_left"), arm=True, seed=1
    )


@pytest.fixture(scope="session")
def hand_dataset(tmp_path_factory: pytest.TempPathFactory) -> LeRobotDataset:
    """Hand only: state/action 12 (hand.*), wrist camera, tactile force and latent; 6 episodes x 24 frames."""
    root = tmp_path_factory.mktemp("ds") / "hand"
    return synthetic.build(
        root, repo_id="synthetic/hand", cameras=("wrist",), arm=False, tactile_raw=False, seed=2
    )


@pytest.fixture(scope="session")
def bare_dataset(tmp_path_factory: pytest.TempPathFactory) -> LeRobotDataset:
    """Arm-hand without tactile features, one camera: for missing-feature errors."""
    root = tmp_path_factory.mktemp("ds") / "bare"
    return synthetic.build(
        root, repo_id="synthetic/bare", n_episodes=2, cameras=("wrist",), tactile=False, seed=3
    )

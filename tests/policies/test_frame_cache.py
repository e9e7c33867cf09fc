"""Training speed paths: frames decoded once per dataset version, frozen-vision SFT on cached tokens, fast sampling."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch
from dexvla_helpers import policy_features, random_batch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from safetensors.torch import load_file

from pipeline.data.read import camera_keys
from pipeline.errors import DatasetError
from pipeline.policies import frame_cache
from pipeline.policies.dexvla import DexVLAPolicy, synthetic
from pipeline.policies.dexvla.action_chunks import ActionChunkDataset, CachedChunkDataset
from pipeline.policies.dexvla.features import image_tokens_key
from pipeline.policies.frame_cache import FrameCache
from pipeline.policies.train import train

CAMERAS = ("observation.images.wrist", "observation.images.scene_left")


@pytest.fixture(scope="module")
def video_dataset(tmp_path_factory: pytest.TempPathFactory) -> LeRobotDataset:
    """Arm-hand, two video cameras, force + latent tactile, written by the project's writer: 3 episodes x 12 frames."""
    root = tmp_path_factory.mktemp("video") / "armhand_video"
    return synthetic.build_video(root, n_episodes=3, episode_length=12, cameras=("wrist", "scene_left"), seed=4)


@pytest.fixture
def count_decodes(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Every video file the frame cache decodes, in order."""
    calls: list[str] = []
    original = frame_cache.decode_video

    def counting(path: Path):
        calls.append(Path(path).parent.parent.name)
        yield from original(path)

    monkeypatch.setattr(frame_cache, "decode_video", counting)
    return calls


def test_frames_are_decoded_once_and_then_reused(video_dataset, count_decodes, tmp_path) -> None:
    first = FrameCache.open(video_dataset.root, cache_dir=tmp_path, progress=False)
    assert sorted(count_decodes) == sorted(CAMERAS) and first.decoded == 2 * 36
    second = FrameCache.open(video_dataset.root, cache_dir=tmp_path, progress=False)
    assert len(count_decodes) == 2 and second.decoded == 0 and second.folder == first.folder
    assert second.frames(CAMERAS[0]).shape == (36, 24, 32, 3)


def test_camera_keys_read_from_info_equal_lerobots(video_dataset, tmp_path) -> None:
    assert camera_keys(video_dataset.root) == video_dataset.meta.camera_keys == list(CAMERAS)
    with pytest.raises(DatasetError, match="no meta/info.json"):
        camera_keys(tmp_path)
    with pytest.raises(DatasetError, match="'observation.images.top' is not a camera"):
        FrameCache.open(video_dataset.root, ["observation.images.top"], cache_dir=tmp_path, progress=False)


def test_cached_samples_equal_lerobots_decoded_ones(video_dataset, tiny, tmp_path, monkeypatch) -> None:
    cache = FrameCache.open(video_dataset.root, cache_dir=tmp_path, progress=False)
    config = tiny(chunk_size=5)
    episodes = [0, 2]
    direct = ActionChunkDataset(
        LeRobotDataset(video_dataset.repo_id, root=video_dataset.root, episodes=episodes, video_backend="pyav"),
        config.action_delta_indices,
    )
    expected = [direct[i] for i in range(len(direct))]  # LeRobot decodes the video here
    import lerobot.datasets.dataset_reader as reader

    def no_decoding(*args, **kwargs):
        raise AssertionError("the cached path decoded a video")

    monkeypatch.setattr(reader, "decode_video_frames", no_decoding)
    keys = [*CAMERAS, "observation.state", "observation.tactile.force", "observation.tactile.latent"]
    cached = CachedChunkDataset(
        LeRobotDataset(video_dataset.repo_id, root=video_dataset.root, episodes=episodes, video_backend="pyav"),
        config.action_delta_indices, keys, cache.arrays,
    )  # fmt: skip
    assert len(cached) == len(expected) == 24
    for i, a in enumerate(expected):
        b = cached[i]
        for key in [*keys, "action", "action_is_pad", "index", "episode_index", "frame_index", "timestamp"]:
            assert b[key].dtype == a[key].dtype and torch.equal(a[key], b[key]), (i, key)
        assert a["task"] == b["task"]


def test_a_changed_dataset_gets_a_new_cache(video_dataset, count_decodes, tmp_path) -> None:
    root = tmp_path / "copy" / "armhand_video"
    shutil.copytree(video_dataset.root, root)
    old = FrameCache.open(root, [CAMERAS[0]], cache_dir=tmp_path / "cache", progress=False)
    kept = old.frames(CAMERAS[0])[0].copy()
    shutil.rmtree(root)
    synthetic.build_video(root, n_episodes=3, episode_length=12, cameras=("wrist", "scene_left"), seed=5)
    new = FrameCache.open(root, [CAMERAS[0]], cache_dir=tmp_path / "cache", progress=False)
    assert new.fingerprint != old.fingerprint and new.folder != old.folder and new.decoded == 36
    assert len(count_decodes) == 2 and not (new.frames(CAMERAS[0])[0] == kept).all()


def test_frozen_vision_sft_trains_on_cached_tokens_and_keeps_the_encoders(video_dataset, tiny, tmp_path) -> None:
    cameras = ["wrist", "scene_left"]
    base = train(tiny(cameras=cameras), video_dataset, tmp_path / "base", steps=2, batch_size=8, progress=False,
                 frame_cache=tmp_path / "cache")  # fmt: skip
    assert base.data_path == "frame_cache"
    sft = train(
        tiny(cameras=cameras, freeze_vision=True, vision_token_views=3, optimizer_lr=1e-2),
        video_dataset, tmp_path / "sft", steps=3, batch_size=8, val_episodes=1, init_from=base.pretrained_dir,
        progress=False, frame_cache=tmp_path / "cache",
    )  # fmt: skip
    assert sft.data_path == "image_tokens" and sft.val_loss is not None
    before = load_file(str(base.pretrained_dir / "model.safetensors"))
    after = load_file(str(sft.pretrained_dir / "model.safetensors"))
    vision = [k for k in before if k.startswith("model.camera_encoders.")]
    trunk = [k for k in before if k.startswith("model.trunk.")]
    assert vision and all(torch.equal(before[k], after[k]) for k in vision)
    assert trunk and any(not torch.equal(before[k], after[k]) for k in trunk)
    tokens = sorted((tmp_path / "cache").glob("*/tokens/*.json"))
    assert len(tokens) == 2 and json.loads(tokens[0].read_text())["shape"][1] == 3


def test_view_zero_of_the_token_cache_is_the_encoder_on_the_recorded_frame(video_dataset, tiny, tmp_path) -> None:
    inputs, outputs, names = policy_features(cameras=("wrist", "scene_left"), tactile=False)
    policy = DexVLAPolicy(tiny(input_features=inputs, output_features=outputs, action_feature_names=names,
                               freeze_vision=True, vision_token_views=2))  # fmt: skip
    cache = FrameCache.open(video_dataset.root, cache_dir=tmp_path, progress=False)
    tokens = policy.cache_image_tokens(cache.arrays, cache.folder, seed=0, progress=False)
    assert tokens[CAMERAS[0]].shape == (36, 2, 2, 32)
    ds = CachedChunkDataset(
        LeRobotDataset(video_dataset.repo_id, root=video_dataset.root, video_backend="pyav"),
        policy.config.action_delta_indices, [*CAMERAS, "observation.state"], cache.arrays, tokens,
    )  # fmt: skip
    item = ds[7]
    assert CAMERAS[0] not in item
    image = torch.from_numpy(cache.frames(CAMERAS[0])[7].copy()).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        expected = policy.model.camera_encoders["wrist"](image)[0]
    torch.testing.assert_close(item[image_tokens_key(CAMERAS[0])], expected, atol=1e-4, rtol=1e-4)  # batched conv rounding
    assert not torch.equal(torch.from_numpy(tokens[CAMERAS[0]][7, 1].copy()), expected)  # view 1 is augmented
    assert not any(p.requires_grad for p in policy.model.camera_encoders.parameters())
    assert all(p.requires_grad for p in policy.model.trunk.parameters())


@pytest.mark.parametrize(("enhance", "routing", "padded"), [(False, "phase_gated", True), (True, "phase_gated", True), (True, "uniform", False)])
def test_optimised_sampling_equals_the_reference_path(tiny, enhance, routing, padded) -> None:
    inputs, outputs, names = policy_features(cameras=("wrist",), action_dim=18)
    config = tiny(input_features=inputs, output_features=outputs, action_feature_names=names,
                  feature_enhancement=enhance, tactile="force_spatial", tactile_routing=routing)  # fmt: skip
    policy = DexVLAPolicy(config).eval()
    batch = random_batch(config, 3, seed=1)
    if padded:  # rows of different lengths and trailing padding: the attention bias is needed
        batch["observation.language.attention_mask"][1, 4:] = False
    else:  # every key of weight 1: the optimised path drops the bias
        batch["observation.language.attention_mask"][:] = True
    del batch["action"], batch["action_is_pad"]
    noise = torch.randn(3, config.chunk_size, config.action_dim, generator=torch.Generator().manual_seed(2))
    fast = policy.predict_action_chunk(batch, noise=noise)
    reference = policy.predict_action_chunk(batch, noise=noise, reference=True)
    torch.testing.assert_close(fast, reference, atol=1e-5, rtol=1e-5)
    assert not torch.equal(fast, policy.predict_action_chunk(batch, noise=noise + 1))


def test_sampling_follows_the_weights_it_caches(tiny) -> None:
    """The optimised path keeps its transposed weights between chunks (equal outputs, cached), and
    re-makes them after an optimiser step or a load: it then still equals the reference path."""
    inputs, outputs, names = policy_features(cameras=("wrist",), action_dim=18)
    config = tiny(input_features=inputs, output_features=outputs, action_feature_names=names, tactile="force")
    policy = DexVLAPolicy(config).eval()
    batch = random_batch(config, 2, seed=3)
    del batch["action"], batch["action_is_pad"]
    noise = torch.randn(2, config.chunk_size, config.action_dim, generator=torch.Generator().manual_seed(4))
    first = policy.predict_action_chunk(batch, noise=noise)
    expert = policy.model.action_expert
    cached = expert._weights_cache
    assert torch.equal(first, policy.predict_action_chunk(batch, noise=noise)) and expert._weights_cache is cached

    with torch.no_grad():  # what an optimiser step does: in place, under no_grad
        for p in expert.parameters():
            p.mul_(1.1)
    stepped = policy.predict_action_chunk(batch, noise=noise)
    assert expert._weights_cache is not cached and not torch.equal(stepped, first)
    torch.testing.assert_close(stepped, policy.predict_action_chunk(batch, noise=noise, reference=True), atol=1e-5, rtol=1e-5)

    other = DexVLAPolicy(config)
    policy.load_state_dict(other.state_dict())
    loaded = policy.predict_action_chunk(batch, noise=noise)
    torch.testing.assert_close(loaded, other.eval().predict_action_chunk(batch, noise=noise, reference=True), atol=1e-5, rtol=1e-5)

"""Tactile latents as a feature: one batch-invariant featuriser in a processor step that owns the autoencoder;
a derived dataset written with it; a rollout computing the same latents, bit for bit."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.processor import PolicyProcessorPipeline

from pipeline.config import TactileAEConfig
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.recording import hand_demos_schema_for
from pipeline.data.schema import OBS_TACTILE_LATENT, OBS_TACTILE_RAW, DatasetSchema, Source, camera_feature
from pipeline.errors import ConfigError
from pipeline.paths import DatasetPaths
from pipeline.policies.hand_data import InputShapeError
from pipeline.policies.tactile_ae import TactileEncoder
from pipeline.policies.tactile_dataset import featurise_dataset, featurised_with
from pipeline.policies.tactile_features import TactileLatentStep, checkpoint_sha256, latents
from pipeline.sim.hand import hand_spec

HAND = hand_spec("xhand")
HW = (24, 32)
TASK = "grasp the red mug"


def _raw(gen: np.random.Generator, n: int) -> np.ndarray:
    """(n, 5, 10, 12, 3) N: a few taxels in contact per pad, most frames with some contact."""
    raw = gen.normal(0, 0.5, (n, 5, 10, 12, 3)) * (gen.random((n, 5, 10, 12, 1)) < 0.1)
    raw[..., 0] = np.abs(raw[..., 0]) * 4
    return raw.astype(np.float32)


def _encoder(path: Path, seed: int) -> Path:
    scale = np.array([0.25, 0.1, 0.08], np.float32)
    return TactileEncoder.create(TactileAEConfig(), (10, 12, 3), scale, seed=seed).save(path)


@pytest.fixture(scope="module")
def ae(tmp_path_factory) -> Path:
    return _encoder(tmp_path_factory.mktemp("ae") / "encoder.pt", seed=0)


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> DatasetPaths:
    """A hand dataset as hand_vla_demos records it (hand_demos features + a wrist video), 3 episodes."""
    base = hand_demos_schema_for(HAND)
    schema = DatasetSchema("hand_vla_demos", base.version, (*base.features, camera_feature("wrist", *HW)))
    root = tmp_path_factory.mktemp("demos")
    store = EpisodeStore(root / "staging", schema)
    gen = np.random.default_rng(0)
    for index, n in enumerate((12, 20, 9)):
        frames = {f.key: gen.normal(0, 0.3, (n, *f.shape)).astype(np.float32) for f in schema.features if not f.is_visual}
        frames[OBS_TACTILE_RAW] = _raw(gen, n)
        frames["provenance.hand_source"] = np.full((n, 1), Source.POLICY, np.int64)
        frames["observation.images.wrist"] = np.repeat(np.linspace(0, 255, n, dtype=np.uint8)[:, None, None, None], 24 * 32 * 3, 1).reshape(n, *HW, 3)
        meta = EpisodeMeta(index=index, source="policy", task=TASK, object_name="red_mug", seed=index, success=True)
        store.put(meta, frames)
    paths = DatasetPaths(str(root / "hand_vla_demos"), "test/hand_vla_demos", "")
    write_lerobot_dataset(store, paths.root, paths.repo_id, schema, card_info={"description": "test demos"}, progress=False)
    return paths


# ---------------------------------------------------------------- the featuriser and its step


def test_latents_are_float32_and_the_same_bits_alone_or_in_any_batch(ae):
    encoder = TactileEncoder.load(ae)
    raw = _raw(np.random.default_rng(1), 300)
    batch = latents(encoder, raw)
    assert batch.shape == (300, 5, 128) and batch.dtype == np.float32
    alone = np.stack([latents(encoder, frame) for frame in raw])
    np.testing.assert_array_equal(batch, alone)  # bitwise: a latent depends on its own frame only
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)  # a rollout worker may run another thread count than the featuriser
        np.testing.assert_array_equal(np.stack([latents(encoder, frame) for frame in raw[:20]]), batch[:20])
    finally:
        torch.set_num_threads(threads)
    np.testing.assert_array_equal(latents(encoder, raw.reshape(3, 100, 5, 10, 12, 3)).reshape(batch.shape), batch)
    np.testing.assert_array_equal(latents(encoder, torch.from_numpy(raw)).numpy(), batch)
    np.testing.assert_allclose(batch, encoder.encode(raw), atol=1e-4)  # the autoencoder's own encoding, up to rounding
    with pytest.raises(InputShapeError, match="raw tactile"):
        latents(encoder, raw[..., :2])


def test_the_step_maps_one_observation_or_a_batch_and_keeps_given_latents(ae):
    step = TactileLatentStep.from_checkpoint(ae)
    assert step.checkpoint_sha256 == checkpoint_sha256(ae) and len(step.checkpoint_sha256) == 64
    pipe = PolicyProcessorPipeline(steps=[step])
    raw = torch.from_numpy(_raw(np.random.default_rng(2), 4))
    one = pipe({OBS_TACTILE_RAW: raw[0]})[OBS_TACTILE_LATENT]
    many = pipe({OBS_TACTILE_RAW: raw})[OBS_TACTILE_LATENT]
    assert one.shape == (5, 128) and many.shape == (4, 5, 128) and one.dtype == torch.float32
    assert torch.equal(many[0], one)
    given = torch.zeros(4, 5, 128)
    assert pipe({OBS_TACTILE_RAW: raw, OBS_TACTILE_LATENT: given})[OBS_TACTILE_LATENT] is given
    with pytest.raises(ConfigError, match="from 'observation.tactile.raw', which the observation lacks"):
        pipe({"observation.state": torch.zeros(12)})
    features = {PipelineFeatureType.OBSERVATION: {OBS_TACTILE_RAW: PolicyFeature(FeatureType.STATE, (5, 10, 12, 3))}}
    assert step.transform_features(features)[PipelineFeatureType.OBSERVATION][OBS_TACTILE_LATENT].shape == (5, 128)


def test_the_step_saves_its_autoencoder_with_the_pipeline(ae, tmp_path):
    step = TactileLatentStep.from_checkpoint(ae)
    PolicyProcessorPipeline(steps=[step], name="policy_preprocessor").save_pretrained(tmp_path)
    config = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    assert config["steps"][0]["registry_name"] == "dexcopilot_tactile_latent"
    assert config["steps"][0]["config"]["checkpoint_sha256"] == checkpoint_sha256(ae)
    loaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    raw = _raw(np.random.default_rng(3), 6)
    np.testing.assert_array_equal(loaded.steps[0].latents(raw), step.latents(raw))
    with pytest.raises(ConfigError, match="no autoencoder weights.*from_checkpoint"):
        TactileLatentStep().latents(raw)
    rng = torch.random.get_rng_state()
    TactileLatentStep.from_checkpoint(ae), TactileLatentStep()
    assert torch.equal(torch.random.get_rng_state(), rng)  # building a step leaves a training run's seed stream alone


# ---------------------------------------------------------------- offline == online


def test_offline_latents_equal_the_latents_a_rollout_computes(demos, ae, tmp_path, tiny):
    from pipeline.policies.lerobot_slot import load_policy

    out = DatasetPaths(str(tmp_path / "hand_vla_features"), "test/hand_vla_features", "")
    summary = featurise_dataset(demos, out, ae, HAND.finger_names, {"description": "featurised"}, progress=False)
    assert summary["frames"] == 41 and summary["tactile_ae"]["sha256"] == checkpoint_sha256(ae)
    ds = LeRobotDataset(out.repo_id, root=out.root, video_backend="pyav")
    assert tuple(ds.meta.features[OBS_TACTILE_LATENT]["shape"]) == (5, 128)
    assert OBS_TACTILE_LATENT in ds.meta.stats
    columns = pq.read_schema(Path(out.root, "data/chunk-000/file-000.parquet")).names  # videos have no column
    assert columns[columns.index("provenance.hand_source") + 1] == OBS_TACTILE_LATENT
    # the videos are the source's files (hard links), and the card names the source and the autoencoder
    videos = sorted(Path(demos.root, "videos").rglob("*.mp4"))
    assert videos and all(os.path.samefile(v, Path(out.root, v.relative_to(demos.root))) for v in videos)
    assert ds[20]["observation.images.wrist"].shape == (3, *HW)  # LeRobot decodes them from the derived dataset
    card = Path(out.root, "README.md").read_text()
    assert demos.repo_id in card and checkpoint_sha256(ae) in card

    policy = load_policy(_dexvla(tmp_path, tiny), TASK, tactile_encoder=ae, seed=0)  # the rollout path
    table = ds.hf_dataset.with_format("numpy")[:]
    for i in range(ds.num_frames):
        obs = _env_obs(table, i)
        online = policy.latent_step.observation(policy._frame(obs))[OBS_TACTILE_LATENT]
        np.testing.assert_array_equal(online.numpy(), table[OBS_TACTILE_LATENT][i], err_msg=f"frame {i}")
    assert np.isfinite(policy.act(_env_obs(table, 0))).all()


def test_a_retrained_autoencoder_refeaturises_without_touching_the_source(demos, ae, tmp_path):
    from pipeline.data.derive import tree_digest

    before = tree_digest(demos.root)
    out = DatasetPaths(str(tmp_path / "features"), "test/features", "")
    featurise_dataset(demos, out, ae, HAND.finger_names, {}, progress=False)
    first = LeRobotDataset(out.repo_id, root=out.root).hf_dataset.with_format("numpy")[:][OBS_TACTILE_LATENT]
    retrained = _encoder(tmp_path / "retrained.pt", seed=1)
    summary = featurise_dataset(demos, out, retrained, HAND.finger_names, {}, progress=False)
    second = LeRobotDataset(out.repo_id, root=out.root).hf_dataset.with_format("numpy")[:][OBS_TACTILE_LATENT]
    assert summary["tactile_ae"]["sha256"] == checkpoint_sha256(retrained) != checkpoint_sha256(ae)
    assert featurised_with(out.root) == checkpoint_sha256(retrained) and featurised_with(demos.root) is None
    assert not np.array_equal(first, second)
    assert tree_digest(demos.root) == before


def test_a_policy_saved_with_another_autoencoder_refuses_this_one(ae, tmp_path, tiny):
    from pipeline.policies.lerobot_slot import load_policy

    own = TactileLatentStep.from_checkpoint(_encoder(tmp_path / "own.pt", seed=5))
    path = _dexvla(tmp_path, tiny, step=own)
    policy = load_policy(path, TASK, seed=0)  # the checkpoint carries its autoencoder: no tactile_encoder needed
    assert policy.latent_step.checkpoint_sha256 == own.checkpoint_sha256
    with pytest.raises(ConfigError, match="saved with tactile autoencoder sha256"):
        load_policy(path, TASK, tactile_encoder=ae)


# ---------------------------------------------------------------- helpers


def _env_obs(table: dict[str, np.ndarray], i: int) -> dict[str, np.ndarray]:
    """The env observation that recorded frame i (DexEnv's keys)."""
    return {
        "hand_qpos": table["observation.state"][i], "hand_effort": table["observation.effort"][i],
        "tactile_raw": table[OBS_TACTILE_RAW][i], "tactile_force": table["observation.tactile.force"][i],
        "tactile_slip": table["observation.tactile.slip"][i], "image_wrist": np.zeros((*HW, 3), np.uint8),
    }  # fmt: skip


def _dexvla(tmp_path: Path, tiny, step: TactileLatentStep | None = None) -> str:
    """A tiny DexGrasp-VLA checkpoint reading the wrist camera, hand state, force and latent tactile;
    with `step`, its saved preprocessor starts with that tactile latent step."""
    from lerobot.policies.factory import make_pre_post_processors

    from pipeline.policies.dexvla import DexVLAPolicy
    from pipeline.policies.tactile_features import with_step

    names = [f"hand.{a.joint}" for a in HAND.actuators]
    inputs = {
        "observation.images.wrist": PolicyFeature(FeatureType.VISUAL, (3, *HW)),
        "observation.state": PolicyFeature(FeatureType.STATE, (12,)),
        "observation.tactile.force": PolicyFeature(FeatureType.STATE, (5, 3)),
        OBS_TACTILE_LATENT: PolicyFeature(FeatureType.STATE, (5, 128)),
    }
    config = tiny(input_features=inputs, output_features={"action": PolicyFeature(FeatureType.ACTION, (12,))},
                  action_feature_names=names, cameras=["wrist"], tactile="force_spatial")  # fmt: skip
    torch.manual_seed(0)
    policy = DexVLAPolicy(config)
    stats = {k: {"mean": torch.zeros(ft.shape[-1]), "std": torch.ones(ft.shape[-1])}
             for k, ft in {**inputs, **config.output_features}.items() if ft.type is not FeatureType.VISUAL}  # fmt: skip
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    pre = with_step(pre, step) if step is not None else pre
    out = tmp_path / ("with_step" if step is not None else "plain")
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return str(out)


def test_an_evaluation_cycling_its_contenders_loads_each_checkpoint_once(ae, tmp_path, tiny):
    from pipeline.policies import lerobot_slot

    paths = []
    for i in range(6):  # more than the old cache of 4: hand_vla_eval cycles five VLAs per trial
        folder = tmp_path / f"vla{i}"
        folder.mkdir()
        paths.append(_dexvla(folder, tiny))
    lerobot_slot._load.cache_clear()
    for _ in range(3):  # three trials, every contender in turn
        policies = [lerobot_slot.load_policy(p, TASK, tactile_encoder=ae, seed=0) for p in paths]
    info = lerobot_slot._load.cache_info()
    assert (info.misses, info.hits) == (6, 12), info
    assert len({id(p.policy) for p in policies}) == 6  # one model per checkpoint, shared across trials

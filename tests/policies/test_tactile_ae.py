"""Tactile autoencoder: shapes, errors, reconstruction of synthetic contact patches, latents, save/load, seeds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.errors import DatasetError
from pipeline.policies.hand_data import CheckpointError, InputShapeError
from pipeline.policies.tactile_ae import TactileAEConfig, TactileEncoder
from pipeline.policies.tactile_ae_train import (
    TactileAEResult,
    TactileAETrainConfig,
    contact_mask,
    contact_rms,
    train_tactile_ae,
)

ROWS, COLS = 10, 12
MAP = (ROWS, COLS, 3)
# Short but real training: the default network, 200 steps (about 10 s on one core). Held-out FVU over
# seeds 0-7 was 0.04-0.12 with these settings; the thresholds below leave twice that.
SHORT = TactileAETrainConfig(
    steps=200, batch_size=128, lr=5e-3, warmup_steps=20, eval_every=50, val_fraction=0.25
)


def blob_maps(gen: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n single-contact taxel maps (n, 10, 12, 3) N: a Gaussian patch at a random (row, col) whose radius grows
    with the normal force (Hertz-like, ~F^(1/3)), cut off at 3 sigma, with a random shear direction."""
    row, col = gen.uniform(0, ROWS - 1, n), gen.uniform(0, COLS - 1, n)
    force = gen.uniform(0.3, 6.0, n)
    sigma = np.clip(0.9 * np.cbrt(force), 0.6, 2.5)  # taxels
    rr, cc = np.mgrid[0:ROWS, 0:COLS]
    d2 = ((rr - row[:, None, None]) ** 2 + (cc - col[:, None, None]) ** 2) / sigma[:, None, None] ** 2
    weight = np.exp(-0.5 * d2) * (d2 <= 9.0)
    weight /= weight.sum(axis=(1, 2), keepdims=True)
    axes = np.concatenate([np.ones((n, 1)), gen.normal(0, 0.3, (n, 2))], axis=1)  # [normal, shear_1, shear_2]
    maps = force[:, None, None, None] * weight[..., None] * axes[:, None, None, :]
    return maps.astype(np.float32), row, col


def tactile_frames(
    seed: int, n_episodes: int, length: int, contact_share: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Raw tactile (N, 5, 10, 12, 3) where each fingertip touches with probability contact_share; episode ids (N,)."""
    gen = np.random.default_rng(seed)
    n = n_episodes * length
    raw = np.zeros((n, 5, ROWS, COLS, 3), np.float32)
    touching = gen.random((n, 5)) < contact_share
    raw[touching] = blob_maps(gen, int(touching.sum()))[0]
    return raw, np.repeat(np.arange(n_episodes), length)


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    return tactile_frames(seed=1, n_episodes=24, length=30)


@pytest.fixture(scope="module")
def trained(data: tuple[np.ndarray, np.ndarray]) -> TactileAEResult:
    return train_tactile_ae(*data, TactileAEConfig(), SHORT, progress=False)


def test_encode_shapes_and_dtypes() -> None:
    enc = TactileEncoder.create(TactileAEConfig(), MAP, np.ones(3, np.float32), seed=0)
    raw = np.random.default_rng(0).random((2, 3, 5, ROWS, COLS, 3))  # float64 in, float32 out
    z = enc.encode(raw)
    assert isinstance(z, np.ndarray) and z.shape == (2, 3, 5, 128) and z.dtype == np.float32
    zt = enc.encode(torch.zeros(4, 5, ROWS, COLS, 3))
    assert isinstance(zt, torch.Tensor) and zt.shape == (4, 5, 128) and zt.dtype == torch.float32
    assert enc.encode(raw[0, 0]).shape == (5, 128)
    assert enc.encode(np.zeros((0, 5, ROWS, COLS, 3))).shape == (0, 5, 128)
    assert enc.reconstruct(raw).shape == raw.shape
    np.testing.assert_allclose(
        enc.encode(raw)[1, 2], enc.encode(raw[1, 2]), atol=1e-6
    )  # batching-independent


@pytest.mark.parametrize("shape", [(5, COLS, ROWS, 3), (ROWS, COLS, 3), (5, ROWS, COLS)])
def test_wrong_shape_names_the_expected_one(shape: tuple[int, ...]) -> None:
    enc = TactileEncoder.create(TactileAEConfig(), MAP, np.ones(3, np.float32), seed=0)
    with pytest.raises(InputShapeError, match=r"expected \(\.\.\., (tips, )?10, 12, 3\)"):
        enc.encode(np.zeros(shape, np.float32))


def test_any_number_of_fingertips_and_the_grid_it_was_built_for() -> None:
    enc = TactileEncoder.create(TactileAEConfig(), MAP, np.ones(3, np.float32), seed=0)
    assert enc.encode(np.zeros((4, ROWS, COLS, 3), np.float32)).shape == (4, 128)  # the encoder is per fingertip
    small = TactileEncoder.create(TactileAEConfig(), (6, 8, 3), np.ones(3, np.float32), seed=0)
    assert small.encode(np.zeros((5, 6, 8, 3), np.float32)).shape == (5, 128)
    with pytest.raises(Exception, match="even taxel grid"):
        TactileEncoder.create(TactileAEConfig(), (5, 8, 3), np.ones(3, np.float32), seed=0)


def test_reconstruction_well_below_signal_variance(
    trained: TactileAEResult, data: tuple[np.ndarray, np.ndarray]
) -> None:
    contact, everything = trained.held_out_contact, trained.held_out_all
    assert contact is not None and everything is not None
    assert contact.fvu < 0.25 and contact.mse_n2 < 0.25 * contact.variance_n2
    assert everything.fvu < 0.25 and everything.n_maps > contact.n_maps
    assert max(contact.fvu_by_axis) < 0.4
    assert trained.curve[-1]["val_loss"] < trained.curve[0]["val_loss"] / 3  # type: ignore[operator]
    assert [c["step"] for c in trained.curve] == [50, 100, 150, 200]
    episodes = set(np.unique(data[1]).tolist())
    assert set(trained.train_episodes) | set(trained.val_episodes) == episodes
    assert not set(trained.train_episodes) & set(trained.val_episodes) and len(trained.val_episodes) == 6
    assert {"held_out_contact_fvu", "held_out_all_mse_n2", "train_seconds"} <= set(trained.metrics())


def test_latent_recovers_contact_position(trained: TactileAEResult) -> None:
    maps, row, col = blob_maps(np.random.default_rng(5), 900)
    z = trained.encoder.encode_maps(maps).astype(np.float64)
    features = np.c_[z, np.ones(len(z))]
    target = np.c_[row, col]
    fit, test = slice(0, 600), slice(600, None)
    probe = np.linalg.solve(
        features[fit].T @ features[fit] + 1e-2 * np.eye(features.shape[1]), features[fit].T @ target[fit]
    )
    error = np.abs(features[test] @ probe - target[test]).mean(axis=0)  # taxels
    chance = np.abs(target[test] - target[fit].mean(axis=0)).mean(axis=0)  # ~2.5 taxels
    assert np.all(error < 0.4 * chance), (error, chance)


def test_no_contact_reconstructs_as_no_contact(
    trained: TactileAEResult, data: tuple[np.ndarray, np.ndarray]
) -> None:
    maps = data[0].reshape(-1, ROWS, COLS, 3)
    touching = maps[contact_mask(maps, 1e-4)]
    empty = trained.encoder.reconstruct(np.zeros((1, ROWS, COLS, 3), np.float32))
    assert np.sqrt(np.mean(empty**2)) < 0.1 * np.sqrt(np.mean(touching**2))


def test_normalisation_from_training_contact_maps(
    trained: TactileAEResult, data: tuple[np.ndarray, np.ndarray]
) -> None:
    raw, episodes = data
    train_maps = raw[np.isin(episodes, trained.train_episodes)].reshape(-1, ROWS, COLS, 3)
    expected = contact_rms(train_maps[contact_mask(train_maps, SHORT.contact_threshold_n)])
    np.testing.assert_allclose(trained.encoder.taxel_scale, expected, rtol=1e-5)


def test_save_load_gives_identical_outputs(
    trained: TactileAEResult, data: tuple[np.ndarray, np.ndarray], tmp_path
) -> None:
    path = trained.encoder.save(tmp_path / "tactile_ae.pt")
    loaded = TactileEncoder.load(path)
    raw = data[0][:40]
    assert np.array_equal(loaded.encode(raw), trained.encoder.encode(raw))
    assert (
        np.array_equal(loaded.taxel_scale, trained.encoder.taxel_scale)
        and loaded.config == trained.encoder.config
    )
    torch.save({"format": "something_else"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a 'dexcopilot.tactile_ae' checkpoint"):
        TactileEncoder.load(tmp_path / "other.pt")


def test_training_is_deterministic() -> None:
    raw, episodes = tactile_frames(seed=3, n_episodes=6, length=10)
    cfg = TactileAETrainConfig(steps=6, batch_size=32, eval_every=3, val_fraction=0.2)
    small = TactileAEConfig(latent_dim=16, channels=(4, 8))
    a, b = (train_tactile_ae(raw, episodes, small, cfg, progress=False) for _ in range(2))
    c = train_tactile_ae(
        raw, episodes, small, TactileAETrainConfig(**{**cfg.__dict__, "seed": 1}), progress=False
    )
    sa, sb, sc = (r.encoder.model.state_dict() for r in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa) and a.curve == b.curve
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_no_contact_at_all_is_an_error() -> None:
    with pytest.raises(DatasetError, match="no training frame has a contact map"):
        train_tactile_ae(
            np.zeros((20, 5, ROWS, COLS, 3), np.float32), np.repeat(np.arange(4), 5), progress=False
        )

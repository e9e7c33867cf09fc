"""LSTM hand policy: shapes, clear shape errors, a delayed force-stop task it must learn, controller, files, seeds."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
import torch

from pipeline.errors import DatasetError
from pipeline.policies.hand_data import HandDims, HandFrames, InputShapeError
from pipeline.policies.lstm_hand import (
    LSTMHandConfig,
    LSTMHandController,
    LSTMHandPolicy,
    Normalization,
    hand_features,
)
from pipeline.policies.lstm_hand_train import (
    LSTMHandResult,
    LSTMHandTrainConfig,
    train_lstm_hand,
    window_indices,
)

FINGER_OF_JOINT = np.array([0, 0, 0, 1, 1, 1, 2, 2, 3, 3, 4, 4])  # thumb 3, index 3, middle/ring/little 2
XHAND = HandDims(n_joints=12, n_tips=5, rows=10, cols=12)
SMALL = LSTMHandConfig(window=8, hidden_size=32, head_hidden=32)
SHORT = LSTMHandTrainConfig(epochs=15, batch_size=64, lr=3e-3, warmup_steps=10, val_fraction=0.25)


def force_stop_grasps(
    seed: int, n_episodes: int, length: int, delay: int = 4, lead: float = 0.3
) -> HandFrames:
    """Closing grasps whose command stops `delay` frames after some fingertip's normal force first exceeds 0.5 N.

    A closure c advances 0.03 rad a frame while closing; q = gain * c; the action leads q by `lead` rad while
    closing and equals q once stopped. Contact point and stiffness differ per episode, so when to stop is
    only known from the force history of the last `delay` frames.
    """
    gen = np.random.default_rng(seed)
    gain = np.linspace(0.8, 1.2, 12)
    columns: dict[str, list[np.ndarray]] = {k: [] for k in ("state", "effort", "tactile_force", "action")}
    for _ in range(n_episodes):
        c_contact, stiffness, tip_gain = (
            gen.uniform(0.2, 0.7),
            gen.uniform(4.0, 12.0),
            gen.uniform(0.7, 1.3, 5),
        )
        c, crossed = 0.0, None
        for t in range(length):
            normal = stiffness * max(0.0, c - c_contact) * tip_gain  # (5,) N
            if crossed is None and normal.max() > 0.5:
                crossed = t
            closing = crossed is None or t < crossed + delay
            force = np.zeros((5, 3))
            force[:, 0] = normal
            force[:, 1:] = gen.normal(0, 0.05, (5, 2)) * (normal[:, None] > 0)
            columns["state"].append(gain * c + gen.normal(0, 0.005, 12))
            columns["effort"].append(0.02 * normal[FINGER_OF_JOINT] + gen.normal(0, 0.002, 12))
            columns["tactile_force"].append(force)
            columns["action"].append(gain * (c + lead * closing))
            c += 0.03 * closing
    episodes = np.repeat(np.arange(n_episodes), length)
    return HandFrames(episode_index=episodes, dims=XHAND, **{k: np.array(v) for k, v in columns.items()})


@pytest.fixture(scope="module")
def frames() -> HandFrames:
    return force_stop_grasps(seed=2, n_episodes=40, length=50)


@pytest.fixture(scope="module")
def trained(frames: HandFrames) -> LSTMHandResult:
    return train_lstm_hand(frames, SMALL, SHORT, progress=False)


def identity_policy(config: LSTMHandConfig = LSTMHandConfig()) -> LSTMHandPolicy:
    norm = Normalization(np.zeros(39, np.float32), np.ones(39, np.float32))
    return LSTMHandPolicy.create(
        config, XHAND, norm, Normalization(np.zeros(12, np.float32), np.ones(12, np.float32)), seed=0
    )


def test_predict_shapes_and_dtypes() -> None:
    policy = identity_policy()
    y = policy.predict(np.zeros((3, 10, 39)))
    assert isinstance(y, np.ndarray) and y.shape == (3, 12) and y.dtype == np.float32
    yt = policy.predict(torch.zeros(2, 4, 10, 39))
    assert isinstance(yt, torch.Tensor) and yt.shape == (2, 4, 12) and yt.dtype == torch.float32
    x = hand_features(np.zeros((7, 12)), np.ones((7, 12)), np.full((7, 5, 3), 2.0), XHAND)
    assert x.shape == (7, 39) and x.dtype == np.float32 and np.all(x[:, 24:] == 2.0)


@pytest.mark.parametrize("shape", [(3, 8, 39), (3, 10, 36), (10, 24)])
def test_window_or_feature_mismatch_names_expected_shape(shape: tuple[int, ...]) -> None:
    with pytest.raises(InputShapeError, match=r"expected \(\.\.\., 10, 39\).*window of 10 frames"):
        identity_policy().predict(np.zeros(shape, np.float32))


def test_controller_rejects_wrong_frame_shapes() -> None:
    ctl = LSTMHandController(identity_policy())
    with pytest.raises(InputShapeError, match=r"forces has shape \(5, 2\); expected \(5, 3\)"):
        ctl.step(np.zeros(12), np.zeros(12), np.zeros((5, 2)))
    with pytest.raises(InputShapeError, match=r"q_hand has shape \(11,\); expected \(12,\)"):
        ctl.step(np.zeros(11), np.zeros(12), np.zeros(15))


def test_windows_repeat_the_first_frame_at_episode_start() -> None:
    idx = window_indices(np.array([7, 7, 7, 2, 2]), window=3)
    assert idx.tolist() == [[0, 0, 0], [0, 0, 1], [0, 1, 2], [3, 3, 3], [3, 3, 4]]


def test_learns_delayed_force_stop(trained: LSTMHandResult) -> None:
    assert trained.val_mse is not None and trained.val_mean_baseline_mse is not None
    assert trained.val_mse < 0.08 * trained.val_mean_baseline_mse, trained.metrics()
    assert trained.metrics()["val_rmse_rad"] < 0.06  # a fifth of the 0.3 rad lead that closing adds
    assert [c["epoch"] for c in trained.curve] == list(range(1, SHORT.epochs + 1))
    assert set(trained.curve[0]) == {"epoch", "step", "train_loss", "val_loss"}
    assert trained.curve[-1]["val_loss"] < trained.curve[0]["val_loss"]  # type: ignore[operator]
    assert len(trained.val_episodes) == 10 and not set(trained.val_episodes) & set(trained.train_episodes)


def test_memory_and_force_are_what_it_uses(frames: HandFrames, trained: LSTMHandResult) -> None:
    no_memory = train_lstm_hand(frames, dataclasses.replace(SMALL, window=1), SHORT, progress=False)
    blind = dataclasses.replace(
        frames, tactile_force=np.zeros_like(frames.tactile_force), effort=np.zeros_like(frames.effort)
    )
    no_touch = train_lstm_hand(blind, SMALL, SHORT, progress=False)
    assert no_memory.val_mse > 2.5 * trained.val_mse  # type: ignore[operator]
    assert no_touch.val_mse > 1.5 * trained.val_mse  # type: ignore[operator]


def test_controller_matches_windowed_policy(trained: LSTMHandResult, frames: HandFrames) -> None:
    ep = trained.val_episodes[0]
    rows = np.flatnonzero(frames.episode_index == ep)
    x = hand_features(frames.state, frames.effort, frames.tactile_force, XHAND)  # type: ignore[arg-type]
    expected = trained.policy.predict(x[window_indices(frames.episode_index, SMALL.window)[rows]])
    ctl = LSTMHandController(trained.policy)
    for _ in range(2):  # a second episode after reset() starts from a fresh, first-frame-padded window
        ctl.reset()
        got = np.stack(
            [ctl.step(frames.state[i], frames.effort[i], frames.tactile_force[i].ravel()) for i in rows]
        )  # type: ignore[index]
        assert got.dtype == np.float32
        np.testing.assert_allclose(got, expected, atol=1e-5)


def test_act_is_fast_enough_for_30hz() -> None:
    ctl = LSTMHandController(identity_policy())  # the default size
    q, f = np.zeros(12, np.float32), np.zeros((5, 3), np.float32)
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        ctl.reset()
        for _ in range(20):
            ctl.step(q, q, f)
        times = []
        for _ in range(300):
            start = time.perf_counter()
            ctl.step(q, q, f)
            times.append(time.perf_counter() - start)
    finally:
        torch.set_num_threads(previous)
    assert np.median(times) < 2e-3, f"median act() {np.median(times) * 1e3:.2f} ms"


def test_save_load_gives_identical_outputs(trained: LSTMHandResult, frames: HandFrames, tmp_path) -> None:
    path = trained.policy.save(tmp_path / "lstm_hand.pt")
    loaded = LSTMHandPolicy.load(path)
    x = hand_features(frames.state[:50], frames.effort[:50], frames.tactile_force[:50], XHAND)  # type: ignore[index]
    windows = x[window_indices(frames.episode_index[:50], SMALL.window)]
    assert np.array_equal(loaded.predict(windows), trained.policy.predict(windows))
    assert loaded.config == SMALL and np.array_equal(loaded.actions.std, trained.policy.actions.std)
    ctl = LSTMHandController.load(path)
    assert np.array_equal(
        ctl.step(frames.state[0], frames.effort[0], frames.tactile_force[0]), loaded.predict(windows[0])
    )  # type: ignore[index]


def test_training_is_deterministic() -> None:
    data = force_stop_grasps(seed=4, n_episodes=6, length=20)
    cfg, net = (
        LSTMHandTrainConfig(epochs=2, batch_size=32, val_fraction=0.2),
        LSTMHandConfig(window=4, hidden_size=8, head_hidden=0),
    )
    a, b = (train_lstm_hand(data, net, cfg, progress=False) for _ in range(2))
    c = train_lstm_hand(data, net, dataclasses.replace(cfg, seed=1), progress=False)
    sa, sb, sc = (r.policy.net.state_dict() for r in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa) and a.curve == b.curve
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_missing_or_misordered_features_are_errors(frames: HandFrames) -> None:
    with pytest.raises(DatasetError, match="observation.effort"):
        train_lstm_hand(dataclasses.replace(frames, effort=None), SMALL, SHORT, progress=False)
    with pytest.raises(DatasetError, match="contiguous"):
        HandFrames(episode_index=np.array([0, 1, 0]), dims=XHAND)
    with pytest.raises(InputShapeError, match=r"tactile_force has shape \(3, 15\); expected \(3, 5, 3\)"):
        HandFrames(episode_index=np.zeros(3), dims=XHAND, tactile_force=np.zeros((3, 15)))


def test_reads_a_hand_demos_lerobot_dataset(tmp_path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from pipeline.data.recording import hand_demos_schema_for
    from pipeline.data.schema import HAND_SOURCE, OBS_TACTILE_SLIP
    from pipeline.policies.tactile_ae import TactileAEConfig, TactileEncoder
    from pipeline.sim.hand import hand_spec

    features = hand_demos_schema_for(hand_spec("xhand")).lerobot_features()  # the real data contract
    ds = LeRobotDataset.create(
        "test/hand", root=tmp_path / "hand", fps=30, features=features, use_videos=False
    )
    source = force_stop_grasps(seed=5, n_episodes=3, length=12)
    raw = np.random.default_rng(0).random((len(source), 5, 10, 12, 3), dtype=np.float32)
    for i in range(len(source)):
        frame = {
            "observation.state": source.state[i],  # type: ignore[index]
            "observation.effort": source.effort[i],  # type: ignore[index]
            "observation.tactile.force": source.tactile_force[i],  # type: ignore[index]
            "observation.tactile.raw": raw[i],
            OBS_TACTILE_SLIP: np.zeros(5, np.float32),
            HAND_SOURCE: np.zeros(1, np.int64),
            "action": source.action[i],  # type: ignore[index]
            "task": "grasp",
        }
        ds.add_frame(frame)
        if i % 12 == 11:
            ds.save_episode()
    ds.finalize()
    frames = HandFrames.from_lerobot(LeRobotDataset("test/hand", root=tmp_path / "hand"), XHAND)
    assert frames.tactile_raw is not None and frames.episodes.tolist() == [0, 1, 2]
    np.testing.assert_array_equal(frames.tactile_raw, raw)
    np.testing.assert_allclose(frames.action, source.action)  # type: ignore[arg-type]
    result = train_lstm_hand(frames, SMALL, LSTMHandTrainConfig(epochs=1, val_fraction=0.34), progress=False)
    assert result.val_mse is not None and len(result.val_episodes) == 1
    encoder = TactileEncoder.create(TactileAEConfig(), XHAND.map_shape, np.ones(3, np.float32), seed=0)
    assert encoder.encode(frames.tactile_raw).shape == (36, 5, 128)

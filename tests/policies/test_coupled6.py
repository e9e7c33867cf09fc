"""The hand copilot's bootstrap works for the coupled6 hand too: sizes come from its HandSpec (6 joints,
5 fingertips), not from Xhand's. Two real demonstrations -> a LeRobot dataset -> the tactile
autoencoder and the LSTM train on it -> the LSTM grasps in the hand slot."""

from __future__ import annotations

import numpy as np

from pipeline.config import HandDemosConfig, LSTMHandConfig, LSTMHandTrainConfig, SimConfig, TactileAEConfig, TactileAETrainConfig, replace
from pipeline.control.slots import make_hand_policy
from pipeline.data.episodes import EpisodeStore
from pipeline.data.publish import publish_dataset
from pipeline.data.read import open_dataset
from pipeline.data.recording import hand_demos_schema_for
from pipeline.paths import DatasetPaths
from pipeline.policies.hand_data import HandDims, HandFrames
from pipeline.policies.lstm_hand_train import train_lstm_hand
from pipeline.policies.tactile_ae_train import train_tactile_ae
from pipeline.rollout.hand_demo import hand_demo_episode, plan_hand_demos, run_hand_demo
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import save_catalog

HAND = hand_spec("coupled6")


def test_tactile_ae_and_lstm_train_on_a_coupled6_dataset(tmp_path, catalog):
    sim = replace(SimConfig(), hand="coupled6")
    save_catalog(catalog.df, tmp_path / "catalog.parquet")
    specs = plan_hand_demos(HandDemosConfig(n_controller=2, n_teleop=1), catalog, seed=0)
    schema = hand_demos_schema_for(HAND)
    where = DatasetPaths(str(tmp_path / "hand_demos"), "test/coupled6", str(tmp_path / "staging"))
    store = EpisodeStore(where.staging, schema)
    for spec in specs:
        store.put(*hand_demo_episode(sim, tmp_path / "catalog.parquet", spec))
    publish_dataset(store, where, schema, 30, {"description": "coupled6 smoke"}, progress=False)

    dims = HandDims.of(HAND)
    assert dims == HandDims(n_joints=6, n_tips=5, rows=10, cols=12)
    frames = HandFrames.from_lerobot(open_dataset(where), dims)
    assert frames.state.shape[1] == 6 and frames.tactile_raw.shape[1:] == (5, 10, 12, 3)
    ae = train_tactile_ae(frames.tactile_raw, frames.episode_index, TactileAEConfig(latent_dim=16, channels=(4, 8)),
                          TactileAETrainConfig(steps=5, batch_size=32, eval_every=5, val_fraction=0.34), progress=False)  # fmt: skip
    assert ae.encoder.encode(frames.tactile_raw[:3]).shape == (3, 5, 16)
    lstm = train_lstm_hand(frames, LSTMHandConfig(window=4, hidden_size=16, head_hidden=0),
                           LSTMHandTrainConfig(epochs=1, batch_size=64, val_fraction=0.34), progress=False)  # fmt: skip
    assert lstm.val_mse is not None and np.isfinite(lstm.val_mse)
    checkpoint = lstm.policy.save(tmp_path / "lstm.pt")

    policy = make_hand_policy("lstm", hand=HAND, dt=1 / 30, checkpoint=checkpoint)
    demo = run_hand_demo(sim, catalog, specs[0], policy=policy)  # the LSTM in the coupled6 hand slot, closed loop
    assert demo.frames["action"].shape[1] == 6 and np.isfinite(demo.frames["action"]).all()

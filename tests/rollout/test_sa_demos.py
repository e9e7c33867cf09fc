"""sa_demos: the plan alternates the target side and meets the same operator in both variants; a session
with DexGrasp-VLA as copilot runs on the wrist camera and is labelled copilot; a session with DART
noise records its perturbation, converts back from its log, replays open loop to a placement in
joint_abs and in ee_delta, and becomes pi_uni's training data with the arm in ee_delta and the tactile
latents beside it, which stock LeRobot loads."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import Params, SimConfig, TactileAEConfig
from pipeline.control.action_space import encode
from pipeline.data.episodes import EpisodeStore
from pipeline.data.mcap_convert import check_roundtrip
from pipeline.data.publish import publish_dataset
from pipeline.data.read import frame_columns, open_dataset
from pipeline.data.schema import (
    ACTION,
    EE_PERTURBATION,
    EE_TARGET,
    HAND_SOURCE,
    OBS_EE_POSE,
    OBS_STATE,
    OBS_TACTILE_LATENT,
    Source,
)
from pipeline.paths import DatasetPaths
from pipeline.policies.arm_hand_data import derive_arm_hand_data
from pipeline.policies.hand_data import HandDims
from pipeline.rollout.pick_place import pick_place_episode
from pipeline.rollout.replay import replay_session
from pipeline.rollout.sa_demos import attempt_plan, schema_of
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import save_catalog
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.noise import NoiseParams

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))
from dexvla_helpers import tiny_checkpoint  # noqa: E402

HAND = hand_spec("xhand")
LIMITS = MappingLimits((-0.2, -0.3, 0.02), (0.3, 0.3, 0.45), 0.5, 2.0)
SIM = replace(SimConfig(), image_height=24, image_width=32)


def test_the_plan_alternates_sides_and_pairs_the_variants(catalog):
    params = Params()
    shared, full = (attempt_plan(params, catalog, v) for v in ("shared", "full"))
    first = shared.next_round({})
    assert len(first) == 100 and {s.object for s in first} == set(catalog.names("arm_train"))
    for obj in catalog.names("arm_train"):
        sides = [s.target_side for s in first if s.object == obj]
        assert sorted(sides) in ([-1, -1, 1, 1, 1], [-1, -1, -1, 1, 1])  # alternating over its five attempts
    for a, b in zip(first, full.next_round({}), strict=True):
        assert (a.object, a.seed, a.operator, a.noise, a.target_side) == (b.object, b.seed, b.operator, b.noise, b.target_side)
        assert a.copilot == "lerobot" and b.copilot == "force_adaptive" and a.operator.round_grasp_along_reach
        assert 0 <= a.noise.position_m <= 0.01 and 0 <= a.noise.vertical_m <= 0.003


@pytest.fixture(scope="module")
def catalog_file(catalog, tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("catalog") / "catalog.parquet"
    save_catalog(catalog.df, path)
    return str(path)


def test_a_dexgrasp_vla_copilot_drives_the_hand_from_the_wrist_camera(catalog, catalog_file, tmp_path):
    path = tiny_checkpoint(tmp_path / "vla", [f"hand.{a.joint}" for a in HAND.actuators], ("wrist",), (24, 32))
    spec = replace(attempt_plan(Params(), catalog, "shared").attempt(3, 0), copilot_path=path)
    meta, frames = pick_place_episode(SIM, catalog_file, LIMITS, 4.0, True, tmp_path / "logs", spec)
    assert (frames[HAND_SOURCE] == int(Source.COPILOT)).all() and frames["observation.images.wrist"].max() > 0
    assert meta.params["copilot"] == "lerobot" and len(frames[ACTION]) == 120


@pytest.fixture(scope="module")
def noisy_session(catalog, catalog_file, tmp_path_factory):
    """One shared-autonomy session (force-adaptive copilot) with DART noise, staged and published as a dataset."""
    root = tmp_path_factory.mktemp("sa")
    spec = replace(attempt_plan(Params(), catalog, "shared").attempt(6, 0), copilot="force_adaptive", copilot_path="",
                   noise=NoiseParams(position_m=0.008, vertical_m=0.002, yaw_rad=0.02))  # fmt: skip
    sim = replace(SimConfig(), cameras=("wrist",))  # the real image size: H.264 keeps its PSNR bound there, not at 24 x 32
    schema = schema_of(replace(Params(), sim=sim))
    meta, frames = pick_place_episode(sim, catalog_file, LIMITS, 30.0, True, root / "logs", spec)
    store = EpisodeStore(root / "staging", schema)
    store.put(meta, frames)
    where = DatasetPaths(str(root / "shared_autonomy"), "test/sa", str(root / "staging"))
    publish_dataset(store, where, schema, 30, {"description": "one noisy session"}, progress=False)
    return meta, store.load(meta.index).frames, store, where, root, sim


def test_a_noisy_session_records_its_perturbation_and_converts_back(noisy_session):
    meta, frames, store, where, root, sim = noisy_session
    assert meta.success, meta.signals
    moving = np.abs(frames[EE_PERTURBATION][:, :3]).max(axis=1)
    assert 0.001 < moving.max() < 0.04 and (moving == 0).any()  # perturbed while moving, not while still
    out = check_roundtrip(store, lambda i: root / "logs" / f"session_{i:06d}.mcap", schema_of(replace(Params(), sim=sim)), 30)
    assert out["identical"] == 1


@pytest.mark.parametrize("space", ["joint_abs", "ee_delta"])
def test_the_recorded_actions_replay_to_a_placement(noisy_session, catalog_file, space):
    meta, frames, *_, sim = noisy_session
    result = replay_session(sim, catalog_file, space, meta, frames)
    assert result["placed"] and result["object_error_m"] < 0.02, result


def test_pi_uni_data_has_the_arm_in_ee_delta_and_the_latents(noisy_session, tmp_path):
    from pipeline.policies.tactile_ae import TactileEncoder

    meta, frames, store, where, *_ = noisy_session
    encoder = TactileEncoder.create(TactileAEConfig(), HandDims.of(HAND).map_shape, np.ones(3, np.float32), seed=0).save(tmp_path / "ae.pt")
    out = DatasetPaths(str(tmp_path / "pi_uni_data"), "test/pi_uni_data", str(tmp_path / "staging"))
    summary = derive_arm_hand_data(where, out, "ee_delta", encoder, HAND.finger_names, {"description": "test"}, progress=False)
    assert summary["action_space"] == "ee_delta" and summary["episodes"] == 1
    cols = frame_columns(out.root, [ACTION, OBS_TACTILE_LATENT, "episode_index"])
    want = encode("ee_delta", frames[ACTION][:, :6], frames[OBS_STATE][:, :6], frames[OBS_EE_POSE], frames[EE_TARGET])
    np.testing.assert_array_equal(cols[ACTION][:, :6], want)
    np.testing.assert_array_equal(cols[ACTION][:, 6:], frames[ACTION][:, 6:])
    assert cols[OBS_TACTILE_LATENT].shape == (len(want), 5, 128)
    ds = open_dataset(out)  # stock LeRobot
    assert ds.meta.features[ACTION]["names"][:2] == ["arm.ee_dx", "arm.ee_dy"] and ds.num_episodes == 1
    assert np.allclose(ds.meta.stats[ACTION]["mean"][:6], want.mean(0), atol=1e-6)

"""Arm-hand policy trials: a LeRobot checkpoint whose actions are named in ee_delta drives arm and hand
through the IK, a privileged-state policy drives them without a camera, the occlusion schedule blacks
out the scene cameras once the grasp starts, and the scripted expert runs the same trial."""

from __future__ import annotations

import sys
from pathlib import Path


from pipeline.config import SimConfig, replace
from pipeline.control.action_space import ARM_ACTION_NAMES
from pipeline.rollout.arm_hand_policy import PickPlaceTrial, policy_trial, scripted_trial
from pipeline.sim.env import CameraOcclusion, DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.teleop.mapping import MappingLimits

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))
from dexvla_helpers import tiny_checkpoint  # noqa: E402

HAND = hand_spec("xhand")
SIM = replace(SimConfig(), image_height=24, image_width=32)
CAMERAS = ("scene_left", "scene_right", "wrist")
NAMES = [f"arm.{n}" for n in ARM_ACTION_NAMES["ee_delta"]] + [f"hand.{a.joint}" for a in HAND.actuators]
LIMITS = MappingLimits((-0.2, -0.3, 0.02), (0.3, 0.3, 0.45), 0.5, 2.0)


def test_a_lerobot_policy_in_ee_delta_drives_the_arm_and_hand(catalog, tmp_path):
    path = tiny_checkpoint(tmp_path / "vla", NAMES, CAMERAS, (24, 32), {"observation.ee_command_offset": 6})
    trial = PickPlaceTrial(0, "arm_train", catalog.names("arm_train")[0], 7, 1)
    row = policy_trial(SIM, _catalog_file(catalog, tmp_path), "lerobot", path, trial, max_time_s=1.0)
    assert row["action_space"] == "ee_delta" and not row["success"] and row["duration_s"] == 1.0 and row["rejected_actions"] == 0
    again = policy_trial(SIM, _catalog_file(catalog, tmp_path), "lerobot", path, trial, max_time_s=1.0)
    assert again == row  # seeded: the same trial gives the same row


def test_the_occlusion_schedule_blacks_out_the_scene_cameras_from_the_grasp(catalog):
    env = DexEnv(replace(SIM, render=True), catalog, EnvOptions(mode="arm", scene="pick_place", camera_occlusion=(CameraOcclusion(("scene_left", "scene_right")),)))
    try:
        obs, _ = env.reset(seed=1)
        assert obs["image_scene_left"].max() > 0 and env.grasp_start_s is None
        obs, *_ = env.step({"hand": env.hand.open_targets()})
        assert obs["image_scene_right"].max() > 0  # an open hand: no grasp yet
        closing = env.hand.open_targets() + 0.3
        obs, *_ = env.step({"hand": closing})
        assert env.grasp_start_s is not None
        assert obs["image_scene_left"].max() == obs["image_scene_right"].max() == 0 and obs["image_wrist"].max() > 0
    finally:
        env.close()


def test_the_scripted_expert_places_on_the_same_trial(catalog, tmp_path):
    trial = PickPlaceTrial(0, "arm_train", "grey cereal box", 3, -1)
    row = scripted_trial(SIM, _catalog_file(catalog, tmp_path), LIMITS, "", 30.0, trial)  # "": the force-adaptive copilot
    assert row["success"] and row["operator_attempts"] == 1


def _catalog_file(catalog, tmp_path) -> str:
    from pipeline.sim.objects import save_catalog

    path = tmp_path / "catalog.parquet"
    if not path.is_file():
        save_catalog(catalog.df, path)
    return str(path)

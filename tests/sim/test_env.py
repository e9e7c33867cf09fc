"""Env smoke tests per mode and scene, determinism, occlusion, success signals, clear errors."""

import mujoco
import numpy as np
import pytest

from pipeline.config import GraspCheckConfig, SimConfig, replace
from pipeline.errors import UnknownNameError
from pipeline.rollout.grasp_check import grasp_trial
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.scenes import SCENES


@pytest.mark.parametrize("mode", ["handheld", "arm"])
@pytest.mark.parametrize("scene,n,placement", [("single", 1, "default"), ("clutter", 4, "default"), ("pick_place", 2, "default"), ("single", 1, "corner"), ("single", 1, "orientation")])
def test_env_smoke(catalog, sim, mode, scene, n, placement):
    env = DexEnv(sim, catalog, EnvOptions(mode=mode, scene=scene, n_objects=n, placement=placement, split="arm_train"))
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) or set(obs) == set(env.observation_space.spaces)
    assert obs["tactile_raw"].shape == (5, 10, 12, 3) and obs["hand_qpos"].shape == (12,)
    assert len(info["objects"]) >= 1 and info["objects"][0] in catalog.names("arm_train")
    action = {"hand": obs["hand_target"]}
    action |= {"arm": obs["arm_target"]} if mode == "arm" else {"base": obs["ee_pose"]}
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(action)
    assert all(np.isfinite(v).all() for v in obs.values())
    assert set(info["success"]) >= {"grasped", "lifted", "held", "placed"}
    if scene == "pick_place":
        assert env.layout.target_region is not None
    env.close()


def test_env_is_deterministic_given_seed(catalog, sim):
    runs = []
    for _ in range(2):
        env = DexEnv(sim, catalog, EnvOptions(mode="arm", scene="clutter", n_objects=3))
        obs, _ = env.reset(seed=11)
        for k in range(15):
            obs, *_ = env.step({"arm": obs["arm_target"] + 0.01 * k, "hand": obs["hand_target"] + 0.02})
        runs.append(obs)
    for key in runs[0]:
        np.testing.assert_array_equal(runs[0][key], runs[1][key])


def test_arm_targets_respect_joint_speed_limits(catalog, sim):
    env = DexEnv(sim, catalog, EnvOptions(mode="arm"))
    obs, _ = env.reset(seed=0)
    start = obs["arm_target"].copy()
    obs, *_ = env.step({"arm": start + 3.0})
    step = obs["arm_target"] - start
    assert np.all(step <= np.array([np.pi] * 3 + [2 * np.pi] * 3) / 30 + 1e-6)


def test_cameras_and_occlusion(catalog):
    sim = replace(SimConfig(), render=True, image_height=48, image_width=64)
    env = DexEnv(sim, catalog, EnvOptions(scene="single", occlusion=(0.1, 0.2)))
    obs, _ = env.reset(seed=0)
    for cam in ("scene_left", "scene_right", "wrist"):
        img = obs[f"image_{cam}"]
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 1.0
    hand = {"hand": obs["hand_target"]}
    occluded = [env.step(hand)[0]["image_scene_left"].any() for _ in range(8)]
    assert occluded[:2] == [True, True] and not any(occluded[3:5]) and occluded[-1]
    env.close()


@pytest.mark.parametrize("mode,scene", [("handheld", "clutter"), ("arm", "pick_place")])
def test_camera_rig_draws_what_mujocos_default_renderer_draws(catalog, mode, scene):
    """The rig's renderer is made on the first render, with a smaller scene buffer and no shadow map:
    the same pixels, and the model keeps its shadow map size."""
    sim = replace(SimConfig(), render=True)
    env = DexEnv(sim, catalog, EnvOptions(mode=mode, scene=scene, n_objects=4))
    env.render_images = False
    obs, _ = env.reset(seed=3)
    assert env._cameras._renderer is None and not obs["image_wrist"].any()  # nothing rendered, nothing made
    env.render_images = True
    obs, _ = env.reset(seed=3)
    assert env._cameras._renderer is not None and env.model.vis.quality.shadowsize == 4096  # MuJoCo's default, restored
    reference = mujoco.Renderer(env.model, sim.image_height, sim.image_width)
    reference.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(sim.shadows)
    reference.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    for cam in sim.cameras:
        reference.update_scene(env.data, camera=cam)
        assert np.array_equal(obs[f"image_{cam}"], reference.render()), cam
    reference.close()
    env.close()


def test_scripted_grasp_lifts_and_holds_a_can(catalog, sim):
    """Success signals on a real grasp: an object the scripted grasp holds is grasped, lifted, held."""
    cans = [n for n in catalog.names() if catalog.row(n).family == "cylinder"]
    results = [grasp_trial(sim, catalog, n, GraspCheckConfig(), seed=0) for n in cans[:6]]
    held = [r for r in results if r.held]
    assert len(held) >= 5, results
    assert all(r.lift_m > 0.08 for r in held)
    assert np.median([r.slip_mm for r in held]) < 5.0


def test_clear_errors(catalog, sim):
    with pytest.raises(UnknownNameError, match="unknown mode 'flying'"):
        DexEnv(sim, catalog, EnvOptions(mode="flying"))
    with pytest.raises(UnknownNameError, match="unknown scene 'kitchen'; known scenes: " + ", ".join(sorted(SCENES))):
        DexEnv(sim, catalog, EnvOptions(scene="kitchen"))
    env = DexEnv(sim, catalog, EnvOptions())
    with pytest.raises(UnknownNameError, match="unknown object 'unicorn'"):
        env.reset(seed=0, options={"objects": ["unicorn"]})
    with pytest.raises(UnknownNameError, match="unknown placement"):
        DexEnv(sim, catalog, EnvOptions(placement="upside")).reset(seed=0)
    with pytest.raises(RuntimeError, match="call reset"):
        DexEnv(sim, catalog, EnvOptions()).step({})
    for mode, key, size in (("handheld", "arm", 6), ("arm", "base", 7)):
        other = DexEnv(sim, catalog, EnvOptions(mode=mode))
        other.reset(seed=0)
        with pytest.raises(KeyError, match=f"'{key}' is for {'arm' if key == 'arm' else 'handheld'} mode"):
            other.step({key: np.zeros(size)})


def test_a_90hz_arm_command_stream_is_applied_across_the_tick(sim, catalog):
    from pipeline.sim import ur3e_constants as UR

    env = DexEnv(sim, catalog, EnvOptions(mode="arm"))
    try:
        obs, _ = env.reset(seed=0)
        q0 = obs["arm_target"].astype(float)
        stream = np.stack([q0 + 0.01 * (k + 1) for k in range(3)])
        obs, *_ = env.step({"arm": stream})
        assert np.allclose(obs["arm_target"], stream[-1], atol=1e-6)  # the last target of the tick stands
        too_far = np.stack([q0 + 5.0] * 3)
        before = obs["arm_target"].astype(float)
        obs, *_ = env.step({"arm": too_far})
        step = np.abs(obs["arm_target"] - before)
        assert np.all(step <= np.array(UR.JOINT_SPEED_LIMIT) / sim.control_hz + 1e-5)  # still speed-limited
        with pytest.raises(ValueError, match="arm"):
            env.step({"arm": np.zeros((3, 5))})
    finally:
        env.close()

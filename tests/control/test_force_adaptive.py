"""Force-adaptive controller: fast closure in free space, slowing with force, a grasp that holds."""

import numpy as np

from pipeline.config import SimConfig
from pipeline.control.force_adaptive import ForceAdaptiveController, ForceAdaptiveParams, sample_params
from pipeline.control.grasp_planner import top_down_pregrasp
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec

HAND = hand_spec("xhand")


def test_lead_shrinks_exponentially_with_normal_force():
    ctl = ForceAdaptiveController(HAND, ForceAdaptiveParams(q0=0.8, k=0.1, thumb_lag_s=0.0), 1 / 30)
    q = np.array([HAND.open_pose[a.name] for a in HAND.actuators])
    raw = np.zeros((5, 10, 12, 3), dtype=np.float32)
    free = ctl.act({"hand_qpos": q, "tactile_raw": raw}) - q
    raw[:, 4, 6, 0] = 10.0  # 10 N on every pad
    pressed = ctl.act({"hand_qpos": q, "tactile_raw": raw}) - q
    moving = np.abs(free) > 1e-9
    assert moving.sum() >= 8
    np.testing.assert_allclose(np.abs(pressed[moving]), np.abs(free[moving]) * np.exp(-0.1 * 10.0), rtol=1e-6)


def test_thumb_waits_for_its_lag():
    ctl = ForceAdaptiveController(HAND, ForceAdaptiveParams(thumb_lag_s=0.1), 1 / 30)
    q = np.array([HAND.open_pose[a.name] for a in HAND.actuators])
    raw = np.zeros((5, 10, 12, 3), dtype=np.float32)
    thumb = np.array([a.joint.startswith("thumb") for a in HAND.actuators])
    first = ctl.act({"hand_qpos": q, "tactile_raw": raw})
    assert np.allclose(first[thumb], np.clip(q, None, None)[thumb])
    for _ in range(4):
        later = ctl.act({"hand_qpos": q, "tactile_raw": raw})
    assert not np.allclose(later[thumb], q[thumb])


def test_sampled_params_stay_in_their_ranges():
    ranges = {"q0": (0.6, 1.0), "k": (0.02, 0.08), "finger_scale": (0.8, 1.2), "thumb_lag_s": (0.0, 0.3)}
    for seed in range(20):
        p = sample_params(np.random.default_rng(seed), ranges)
        assert 0.6 <= p.q0 <= 1.0 and 0.02 <= p.k <= 0.08 and 0.0 <= p.thumb_lag_s <= 0.3
        assert all(0.8 <= s <= 1.2 for s in p.finger_scale)


def test_controller_grasps_and_lifts_a_box(catalog):
    env = DexEnv(SimConfig(), catalog, EnvOptions())
    name = "green cereal box"
    row = catalog.row(name)
    obs, _ = env.reset(seed=1, options={"objects": [name]})
    pregrasp = top_down_pregrasp(env.hand, obs["object_pose"].astype(float), (row.size_x, row.size_y, row.size_z))
    obs, _ = env.reset(seed=1, options={"objects": [name], "hand_pose": pregrasp})
    ctl = ForceAdaptiveController(env.hand, ForceAdaptiveParams(), env.dt)
    forces = []
    for k in range(90):
        pose = pregrasp.copy()
        pose[2] += 0.1 * min(1.0, max(0.0, (k - 40) / 30))
        obs, *_, info = env.step({"base": pose, "hand": ctl.act(obs)})
        forces.append(float(obs["tactile_raw"][..., 0].sum()))
    assert info["success"]["grasped"] and info["success"]["lift_m"] > 0.08
    assert max(forces[:5]) < 1e-6 < max(forces)  # no touch at the start, a grip later
    env.close()

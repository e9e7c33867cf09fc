"""Success signals: placed needs the object lifted, then at rest inside the region, hand away."""

import mujoco

from pipeline.sim.env import DexEnv, EnvOptions


def _teleport(env, pos):
    m, d = env.model, env.data
    adr = m.jnt_qposadr[m.body_jntadr[env._objects[0]]]
    d.qpos[adr:adr + 3] = pos
    d.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
    d.qvel[m.jnt_dofadr[m.body_jntadr[env._objects[0]]]:][:6] = 0
    mujoco.mj_forward(m, d)


def test_placed_after_lift_and_release_in_the_region(catalog, sim):
    env = DexEnv(sim, catalog, EnvOptions(mode="handheld", scene="pick_place", split="arm_train"))
    obs, info = env.reset(seed=2, options={"objects": ["grey cereal box"]})
    assert not any(info["success"][k] for k in ("grasped", "lifted", "held", "placed"))
    x, y, _ = env.layout.target_region
    start = obs["object_pose"][:3].astype(float)
    # not lifted yet: dropping it into the region is not a placement
    _teleport(env, (x, y, start[2]))
    for _ in range(20):
        obs, *_, info = env.step({})
    assert not info["success"]["placed"]
    _teleport(env, (x, y, start[2] + 0.2))
    _, *_, info = env.step({})
    assert info["success"]["lifted"] and not info["success"]["grasped"]
    for _ in range(45):
        _, *_, info = env.step({})
    assert info["success"]["placed"] and not info["success"]["lifted"]
    env.close()

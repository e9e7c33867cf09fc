"""The occlusion protocol's operator and the env's object load (docs/hand_vla_eval.md)."""

import numpy as np
import pytest

from pipeline.config import HandVLAEvalConfig, ObjectsConfig, SimConfig, replace
from pipeline.operators.disturbance import DisturbanceOperator
from pipeline.operators.handheld_operator import HandheldOperatorParams
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.objects import Catalog, make_catalog
from pipeline.sim.physics import matrix_from_quat

DT = 1 / 30
PREGRASP = np.array([0.05, 0.0, 0.1, 0.5, -0.5, 0.5, -0.5])


def run(protocol: HandVLAEvalConfig = HandVLAEvalConfig()) -> tuple[DisturbanceOperator, list[str], np.ndarray, list[float]]:
    op = DisturbanceOperator(HandheldOperatorParams(approach_s=1.2, tremor_m=0.0), protocol, PREGRASP, np.random.default_rng(0), DT)
    phases, poses, times = [], [], []
    while op.phase != "done":
        phases.append(op.phase)
        times.append(op.t)
        poses.append(op.step())
    return op, phases, np.array(poses), times


def test_schedule_follows_the_plan():
    op, phases, poses, times = run()
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ["approach", "grasp", "lift", "carry", "reorient", "shake", "load"]
    first = {p: times[phases.index(p)] for p in order}
    for phase, start in (("grasp", 0.0), ("lift", 3.0), ("carry", 4.0), ("reorient", 6.0), ("shake", 7.5), ("load", 9.5)):
        assert first[phase] == pytest.approx(1.2 + start, abs=DT + 1e-9), phase
    assert times[-1] == pytest.approx(1.2 + 13.0, abs=DT + 1e-9)
    assert op.occlusion_window == pytest.approx((4.2, 14.2)) and op.load_window == pytest.approx((10.7, 14.2))


def test_the_hand_is_lifted_carried_rolled_and_shaken():
    op, phases, poses, _ = run()
    at = lambda phase: poses[[i for i, p in enumerate(phases) if p == phase]]  # noqa: E731
    assert np.allclose(at("grasp")[:, :3], PREGRASP[:3])  # no early lift: the policy grasps in view
    end_carry = at("carry")[-1]
    assert end_carry[2] == pytest.approx(PREGRASP[2] + 0.10, abs=1e-3)
    assert end_carry[1] == pytest.approx(PREGRASP[1] + 0.15, abs=2e-3)
    q0, q1 = matrix_from_quat(PREGRASP[3:]), matrix_from_quat(at("load")[-1][3:])
    fingers = q0[:, 2]
    assert np.allclose(q1[:, 2], fingers, atol=1e-6)  # a roll about the fingers' axis ...
    assert np.degrees(np.arccos(np.clip(q0[:, 1] @ q1[:, 1], -1, 1))) == pytest.approx(45.0, abs=0.5)  # ... by 45 deg
    shake = at("shake")[:, 2] - (PREGRASP[2] + 0.10)
    assert shake.max() == pytest.approx(0.015, abs=2e-3) and shake.min() == pytest.approx(-0.015, abs=2e-3)
    assert np.allclose(at("load")[:, :3], at("load")[0, :3])  # held still under the pull
    speed = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1) / DT
    assert speed.max() < 0.35  # human-like, no jumps


def test_object_load_pulls_the_target_down_in_its_window():
    sim = replace(SimConfig(), render=False, tactile=False)
    catalog = Catalog(make_catalog(ObjectsConfig(), seed=0))
    env = DexEnv(sim, catalog, EnvOptions(mode="handheld", scene="single", object_load=(0.2, 0.5, 1.0)))
    env.reset(seed=3)
    body = env._objects[0]
    weight = float(env.model.body_subtreemass[body]) * 9.81

    import mujoco  # after pipeline (MUJOCO_GL)

    def support() -> float:  # vertical force the table exerts on the target, N
        m, d, total, f = env.model, env.data, 0.0, np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if body in (b1, b2):
                mujoco.mj_contactForce(m, d, i, f)
                normal = c.frame[:3] * f[0]
                total += abs(normal[2])
        return total

    forces = []
    for _ in range(24):
        env.step({})
        forces.append((env.time, support(), float(env.data.xfrc_applied[body, 2])))
    env.close()
    inside = [s for t, s, _ in forces if 0.3 < t <= 0.5]
    outside = [s for t, s, _ in forces if t > 0.6]
    assert np.median(inside) == pytest.approx(2 * weight, rel=0.15)
    assert np.median(outside) == pytest.approx(weight, rel=0.15)
    assert forces[-1][2] == 0.0

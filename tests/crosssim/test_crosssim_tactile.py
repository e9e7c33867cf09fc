"""PyBullet tactile pads: the same patch model as MuJoCo's, fed from Bullet contact points."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.crosssim.actuation import SoftWeld, apply_object_gravity, robot_servos
from pipeline.crosssim.tactile import BulletTactileSensor
from pipeline.crosssim.world import build_world, to_xyzw
from pipeline.sim.hand import hand_spec
from pipeline.sim.physics import matrix_from_quat, quat_from_matrix
from pipeline.sim.tactile import taxel_sum_in_tip_frame
from pipeline.sim.world import PlacedObject, WorldLayout

PALM_UP = tuple(quat_from_matrix(np.stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]], axis=1).astype(float)))  # as tests/sim/test_tactile.py
HAND = hand_spec("xhand")


def _box(mass: float) -> dict:
    return {"family": "box", "geometry": json.dumps({"x": 0.018, "y": 0.09, "z": 0.012}), "mass_kg": mass, "friction": 1.0, "rgba": (0.9, 0.1, 0.1, 1.0)}


def _settled(objects: tuple[PlacedObject, ...], steps: int = 960):
    world = build_world(WorldLayout(mode="handheld", hand="xhand", objects=objects, hand_pose=(0, 0, 0.3, *PALM_UP)), 1 / 480)
    servos, weld = robot_servos(world, HAND), SoftWeld(world, "xhand", np.array((0, 0, 0.3, *PALM_UP)))
    servos.target = np.zeros(HAND.n_actuators)  # fingers straight, thumb folded away from the pads
    for _ in range(steps):
        servos.apply(*servos.state())
        weld.apply()
        apply_object_gravity(world)
        world.client.stepSimulation()
    return world, BulletTactileSensor(world, HAND)


def test_no_contact_reads_zero() -> None:
    world, ts = _settled((), steps=100)
    r = ts.read()
    world.close()
    assert r.raw.shape == (5, 10, 12, 3) and r.raw.dtype == np.float32
    assert not r.raw.any() and not r.force.any() and not r.slip.any()


def test_fingertip_resultants_balance_the_weight_and_taxels_sum_to_resultants() -> None:
    mass = 0.1
    world, ts = _settled((PlacedObject("load", _box(mass), (0.163, 0.0, 0.3 + 0.0095 + 0.008)),))
    r = ts.read()
    total_world = np.zeros(3)
    for i, link in enumerate(ts.tips):
        orn = world.client.getLinkState(world.robot, link)[5]
        total_world += matrix_from_quat((orn[3], orn[0], orn[1], orn[2])) @ r.force[i]
        np.testing.assert_allclose(taxel_sum_in_tip_frame(ts.pads[i], r.raw[i]), r.force[i], atol=1e-4)
    world.close()
    weight = mass * 9.81
    assert (np.abs(r.force).sum(axis=1) > 0.05).sum() >= 3  # the box rests on several tips
    assert total_world[2] == pytest.approx(weight, rel=0.05)
    assert np.hypot(*total_world[:2]) < 0.05 * weight
    assert (r.raw[..., 0] >= -1e-6).all()  # pads push, never pull


def test_quaternion_order_round_trips() -> None:
    q = np.array([0.5, -0.5, 0.5, -0.5])
    assert to_xyzw(q) == (-0.5, 0.5, -0.5, 0.5)

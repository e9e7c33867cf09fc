"""Tactile pads: forces sum to resultants, patches light only under contact, weight is balanced."""

import mujoco
import numpy as np
import pytest

from pipeline.sim.hand import hand_spec
from pipeline.sim.physics import quat_from_matrix
from pipeline.sim.tactile import TactileSensor, taxel_sum_in_tip_frame
from pipeline.sim.world import HAND_MOCAP, WorldLayout, build_spec

# Palm up, fingers along world +x: hand y (palmar) -> world +z, hand z -> world +x.
PALM_UP = quat_from_matrix(np.stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]], axis=1).astype(float))
HAND = hand_spec("xhand")


def _hand_with(extra, hand_z=0.3):
    spec = build_spec(WorldLayout(mode="handheld", hand="xhand", hand_pose=(0, 0, hand_z, *PALM_UP)), 1 / 480)
    extra(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    for a in HAND.actuators:  # fingers straight, thumb folded away from the pads
        d.ctrl[m.actuator("hand/" + a.name).id] = {"thumb_rot": 0.0}.get(a.name, 0.0)
    return m, d, TactileSensor(m, HAND)


def _tip_pos(m, d, finger):
    mujoco.mj_kinematics(m, d)
    b = m.body(f"hand/{finger}_tip").id
    return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()


def test_no_contact_reads_zero():
    m, d, ts = _hand_with(lambda s: None)
    for _ in range(200):
        mujoco.mj_step(m, d)
    r = ts.read(d)
    assert r.raw.shape == (5, 10, 12, 3) and r.raw.dtype == np.float32
    assert not r.raw.any() and not r.force.any() and not r.slip.any()


def _box_on_tips(spec, mass=0.1, x=0.163):
    # a light flat box resting across the four fingers' distal pads (hand frame z ~ 0.14-0.18)
    b = spec.worldbody.add_body(name="load", pos=[x, 0.0, 0.3 + 0.0095 + 0.008])
    b.add_freejoint()
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.009, 0.045, 0.006], mass=mass, condim=4,
               friction=[1.0, 0.01, 0.0001], rgba=[0.9, 0.1, 0.1, 1])


def test_fingertip_resultants_balance_the_weight_and_taxels_sum_to_resultants():
    mass = 0.1
    m, d, ts = _hand_with(lambda s: _box_on_tips(s, mass))
    for _ in range(960):
        mujoco.mj_step(m, d)
    r = ts.read(d)
    total_world = np.zeros(3)
    for i, tip in enumerate(ts.tip_bodies):
        R = d.xmat[tip].reshape(3, 3)
        total_world += R @ r.force[i]
        # every tip's taxel map, rotated to the tip frame and summed, is that tip's resultant
        np.testing.assert_allclose(taxel_sum_in_tip_frame(ts.pads[i], r.raw[i]), r.force[i], atol=1e-4)
    weight = mass * 9.81
    assert (np.abs(r.force).sum(axis=1) > 0.05).sum() >= 3  # the box rests on several tips
    assert total_world[2] == pytest.approx(weight, rel=0.05)
    assert np.hypot(*total_world[:2]) < 0.05 * weight
    assert (r.raw[..., 0] >= -1e-6).all()  # pads push, never pull


def _press(m, d, ts, mocap_z):
    mid = m.body(HAND_MOCAP).mocapid[0]
    d.mocap_pos[mid][2] = mocap_z
    for _ in range(480):
        mujoco.mj_step(m, d)
    return ts.read(d)


def _plate(x):
    def add(spec):
        spec.worldbody.add_geom(name="plate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.004, 0.006, 0.01],
                                pos=[x, 0.0285, 0.3 + 0.0095 + 0.01 - 0.0015], rgba=[0.2, 0.2, 0.9, 1])
    return add


@pytest.mark.parametrize("x", [0.150, 0.160])
def test_pressed_fingertip_lights_a_contiguous_patch(x):
    m, d, ts = _hand_with(_plate(x))
    r = _press(m, d, ts, 0.3)
    index = [i for i, f in enumerate(HAND.fingers) if f.name == "index"][0]
    active = r.raw[index, ..., 0] > 1e-5
    assert active.sum() >= 3
    others = [i for i in range(5) if i != index]
    assert not r.raw[others].any()
    # contiguous: one 4-connected component
    seen, stack = set(), [tuple(np.argwhere(active)[0])]
    while stack:
        p = stack.pop()
        if p in seen or not (0 <= p[0] < 10 and 0 <= p[1] < 12) or not active[p]:
            continue
        seen.add(p)
        stack += [(p[0] + 1, p[1]), (p[0] - 1, p[1]), (p[0], p[1] + 1), (p[0], p[1] - 1)]
    assert len(seen) == active.sum()


def test_patch_centroid_follows_the_contact_point():
    centroids = []
    for x in (0.152, 0.166):
        m, d, ts = _hand_with(_plate(x))
        r = _press(m, d, ts, 0.3)
        normal = r.raw[1, ..., 0]  # index fingertip
        rows = np.arange(10)[:, None] * np.ones((1, 12))
        centroids.append(float((normal * rows).sum() / normal.sum()))
    assert centroids[1] > centroids[0] + 1.0  # moved distally by more than a taxel row

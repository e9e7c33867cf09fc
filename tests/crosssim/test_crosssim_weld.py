"""The handheld operator's weld: PyBullet's spring-damper gives way as MuJoCo's soft weld does."""

from __future__ import annotations

import mujoco
import numpy as np
import pybullet as pb
import pytest

from pipeline.control.grasp_planner import closing_synergy
from pipeline.crosssim.actuation import SoftWeld, add_couplings, robot_servos
from pipeline.crosssim.weld import IDENTITY_POSE, PROBE_FORCE_N, weld_stiffness
from pipeline.crosssim.world import build_world
from pipeline.sim.hand import BASE_BODY, hand_spec
from pipeline.sim.hand import names as hand_names
from pipeline.sim.world import WorldLayout, build_spec


def _bullet_offset(hand: str, axis: int) -> float:
    w = build_world(WorldLayout(mode="handheld", hand=hand, hand_pose=IDENTITY_POSE), 1 / 480)
    weld = SoftWeld(w, hand, np.array(IDENTITY_POSE))
    force = [0.0, 0.0, 0.0]
    force[axis] = PROBE_FORCE_N
    for _ in range(960):
        weld.apply()
        w.client.applyExternalForce(w.robot, -1, force, w.base_frame(w.robot)[0].tolist(), pb.WORLD_FRAME)
        w.client.stepSimulation()
    offset = float(w.base_frame(w.robot)[0][axis] - IDENTITY_POSE[axis])
    w.close()
    return offset


@pytest.mark.parametrize("hand", ["xhand", "coupled6"])
def test_weld_gives_way_as_mujocos(hand: str) -> None:
    lin, rot = weld_stiffness(hand)
    assert (lin > 0).all() and (rot > 0).all()
    assert lin[0] < 5e3 and lin[2] < 5e3 < lin[1]  # soft across the palm and along the fingers, stiff along its normal
    for axis in (0, 2):
        assert _bullet_offset(hand, axis) == pytest.approx(PROBE_FORCE_N / lin[axis], rel=0.1), axis
    assert 0 < _bullet_offset(hand, 1) < 1e-3  # the stiff axis: held within a millimetre


def _finger_waving(hand: str, steps: int = 960):
    """Servo targets closing and opening the hand at 1 Hz, from a straight hand at rest."""
    spec = hand_spec(hand)
    return [closing_synergy(spec, 0.5 + 0.5 * np.sin(2 * np.pi * k / 480)) for k in range(steps)]


def _mujoco_excursion(hand: str, pose: tuple) -> float:
    m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=pose), 1 / 480).compile()
    d = mujoco.MjData(m)
    act, b, worst = [m.actuator(a).id for a in hand_names(hand_spec(hand)).actuators], m.body(BASE_BODY).id, 0.0
    for target in _finger_waving(hand):
        d.ctrl[act] = target
        mujoco.mj_step(m, d)
        worst = max(worst, float(np.linalg.norm(d.xpos[b] - pose[:3])))
    return worst


@pytest.mark.parametrize("hand", ["xhand", "coupled6"])
def test_weld_holds_the_hand_while_the_fingers_move(hand: str) -> None:
    """The fingers' reaction moves the held hand about as far as in MuJoCo (a few mm). An explicit
    spring on the light palm went unstable here: the hand drifted centimetres and its joints ran away."""
    pose = (0.05, 0.0, 0.3, 0.5, -0.5, 0.5, -0.5)  # DexEnv's palm-down start
    w = build_world(WorldLayout(mode="handheld", hand=hand, hand_pose=pose), 1 / 480)
    servos, weld = robot_servos(w, hand_spec(hand)), SoftWeld(w, hand, np.array(pose))
    add_couplings(w, hand_spec(hand))
    worst = 0.0
    for target in _finger_waving(hand):
        servos.target = target
        servos.apply(*servos.state())
        weld.apply()
        w.client.stepSimulation()
        worst = max(worst, float(np.linalg.norm(w.base_frame(w.robot)[0] - pose[:3])))
    q = servos.state()[0]
    w.close()
    assert np.isfinite(q).all() and np.abs(q).max() < 4.0
    mj = _mujoco_excursion(hand, pose)
    assert 0.0 < worst < 2.0 * mj, f"hand base {worst * 1e3:.2f} mm off its target (MuJoCo: {mj * 1e3:.2f} mm)"


def _stepped_lift(hand: str, simulator: str, pose: tuple, rise_m: float = 0.004, ticks: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """The hand base's height at every physics step (480 Hz) while the operator's target rises
    `rise_m` at each 30 Hz control tick (a 0.12 m/s lift, as the scripted grasp's), and the target."""
    spec = hand_spec(hand)
    targets = np.repeat(pose[2] + rise_m * np.arange(1, ticks + 1), 16)
    z = []
    if simulator == "mujoco":
        m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=pose), 1 / 480).compile()
        d = mujoco.MjData(m)
        d.ctrl[[m.actuator(a).id for a in hand_names(spec).actuators]] = spec.open_targets()
        b = m.body(BASE_BODY).id
        for target in targets:
            d.mocap_pos[0][2] = target
            mujoco.mj_step(m, d)
            z.append(d.xpos[b][2])
    else:
        w = build_world(WorldLayout(mode="handheld", hand=hand, hand_pose=pose), 1 / 480)
        servos, weld = robot_servos(w, spec), SoftWeld(w, hand, np.array(pose))
        add_couplings(w, spec)
        servos.target = spec.open_targets()
        for target in targets:
            weld.target = np.array([*pose[:2], target, *pose[3:]])
            servos.apply(*servos.state())
            weld.apply()
            w.client.stepSimulation()
            z.append(w.base_frame(w.robot)[0][2])
        w.close()
    return np.array(z), targets


@pytest.mark.parametrize("hand", ["xhand", "coupled6"])
def test_weld_follows_a_stepped_target_as_mujocos(hand: str) -> None:
    """MuJoCo's weld approaches a target that jumps at the control rate critically damped over a few
    milliseconds. A spring with MuJoCo's static stiffness jumped there in one step and overshot; the
    extra shaking slid cans 2-3 cm out of the grip during the scripted lift (docs/crosssim.md)."""
    pose = (0.05, 0.0, 0.3, 0.5, -0.5, 0.5, -0.5)  # palm down: the lift is along the weld's stiff palm normal
    peak, overshoot = {}, {}
    for simulator in ("mujoco", "pybullet"):
        z, targets = _stepped_lift(hand, simulator, pose)
        peak[simulator] = float(np.abs(np.diff(z, 2)).max() * 480**2)  # m/s^2
        overshoot[simulator] = float((z - targets).max())
        assert abs(z[-1] - targets[-1]) < 1e-3, simulator
    assert overshoot["pybullet"] < 5e-4, overshoot  # MuJoCo: none; the stiff spring alone: 1.3-1.4 mm
    assert peak["pybullet"] < 1.5 * peak["mujoco"], peak  # the stiff spring alone: 3.9x

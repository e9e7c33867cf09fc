import mujoco
import pytest

from pipeline.errors import UnknownNameError
from pipeline.sim.hand import hand_spec, names
from pipeline.sim.world import WorldLayout, build_spec


def _model(hand: str):
    m = build_spec(WorldLayout(mode="handheld", hand=hand, hand_pose=(0, 0, 0.4, 1, 0, 0, 0)), 1 / 480).compile()
    return m, mujoco.MjData(m)


def test_xhand_layout_is_12_dof():
    h = hand_spec("xhand")
    assert h.n_actuators == 12
    per_finger = {f.name: sum(len(s.joints) for s in f.segments) for f in h.fingers}
    assert per_finger == {"thumb": 3, "index": 3, "middle": 2, "ring": 2, "little": 2}
    m, _ = _model("xhand")
    assert m.nu == 12 and m.neq == 1  # 12 servos; the weld of the handheld base


def test_coupled_hand_has_fewer_actuators_and_coupled_joints():
    h = hand_spec("coupled6")
    assert h.n_actuators == 6 and len(h.couplings) == 5
    m, d = _model("coupled6")
    hn = names(h)
    for a in h.actuators:
        d.ctrl[m.actuator("hand/" + a.name).id] = 0.8 * h.closed_pose[a.name]
    for _ in range(480):
        mujoco.mj_step(m, d)
    for c in h.couplings:
        lead = d.qpos[m.joint("hand/" + c.leader).qposadr[0]]
        follow = d.qpos[m.joint("hand/" + c.follower).qposadr[0]]
        assert lead > 0.3
        assert follow == pytest.approx(c.ratio * lead, abs=0.03)
    assert len(hn.tip_bodies) == 5


def test_servos_track_targets_in_free_space():
    h = hand_spec("xhand")
    m, d = _model("xhand")
    target = {a.name: 0.5 * h.closed_pose[a.name] + 0.5 * h.open_pose[a.name] for a in h.actuators}
    for a in h.actuators:
        d.ctrl[m.actuator("hand/" + a.name).id] = target[a.name]
    for _ in range(960):
        mujoco.mj_step(m, d)
    for a in h.actuators:
        assert d.qpos[m.joint("hand/" + a.joint).qposadr[0]] == pytest.approx(target[a.name], abs=0.05)


def test_unknown_hand():
    with pytest.raises(UnknownNameError, match="unknown hand 'shadow'"):
        hand_spec("shadow")

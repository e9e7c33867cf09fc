"""The hand slot: a copilot stays open until the object is between the fingers and the hand is still,
runs its controller while grasping, and opens on the operator's release."""

import numpy as np

from pipeline.data.schema import Source
from pipeline.sim.hand import hand_spec
from pipeline.teleop.arm_slot import ArmTick
from pipeline.teleop.copilot import HandCopilot, PolicyTrigger, ProximityTrigger, grasp_box

HAND = hand_spec("xhand")
PALM_DOWN = np.array([0.5, -0.5, 0.5, -0.5])  # hand y (palmar) -> world -z, fingers -> world +x


class _Closer:
    name = "closer"

    def __init__(self):
        self.resets = 0

    def reset(self, seed=None):
        self.resets += 1

    def act(self, obs):
        return np.full(len(HAND.actuators), 0.7)


def _arm(release: bool) -> ArmTick:
    return ArmTick(np.zeros((3, 6)), Source.OPERATOR, release=release)


def _obs(object_below_m: float, ee_x: float = 0.0) -> dict:
    box = grasp_box(HAND)
    along = 0.5 * (box.z[0] + box.z[1])  # object centre along the fingers, in the box
    return {
        "ee_pose": np.array([ee_x, 0.0, 0.2, *PALM_DOWN], dtype=np.float32),
        "object_pose": np.array([ee_x + along, 0.0, 0.2 - object_below_m, 1, 0, 0, 0], dtype=np.float32),
        "hand_qpos": np.zeros(12, np.float32), "tactile_raw": np.zeros((5, 10, 12, 3), np.float32),
    }  # fmt: skip


def test_waits_for_the_object_and_stillness_then_grasps_then_releases():
    controller = _Closer()
    copilot = HandCopilot(HAND, controller, ProximityTrigger(HAND, 1 / 30))
    far = _obs(0.20)
    for _ in range(20):  # still, but the object is far below the palm
        assert np.allclose(copilot.act(far, _arm(False)), copilot.open_pose)
    for k in range(5):  # the operator brings the hand over the object ...
        copilot.act(_obs(0.04, ee_x=0.01 * (k - 5)), _arm(False))
    near = _obs(0.04)  # ... and stops there
    acts = [copilot.act(near, _arm(False)) for _ in range(10)]
    assert np.allclose(acts[0], copilot.open_pose)  # needs STILL_S of stillness first
    assert copilot.state == "grasping" and np.allclose(acts[-1], 0.7) and controller.resets == 1
    assert np.allclose(copilot.act(near, _arm(True)), copilot.open_pose) and copilot.state == "releasing"
    copilot.act(near, _arm(False))
    assert copilot.state == "releasing"  # still around the object: stays open, does not re-grasp
    copilot.act(far, _arm(False))
    assert copilot.state == "open"  # moved away: re-armed for another attempt


def test_a_moving_hand_does_not_trigger():
    copilot = HandCopilot(HAND, _Closer(), ProximityTrigger(HAND, 1 / 30))
    for k in range(30):
        copilot.act(_obs(0.04, ee_x=0.01 * k), _arm(False))  # 0.3 m/s sweep over the object
    assert copilot.state == "open"


def test_always_trigger_runs_the_policy_from_the_start():
    copilot = HandCopilot(HAND, _Closer(), PolicyTrigger())
    assert np.allclose(copilot.act(_obs(0.5), _arm(False)), 0.7)


def test_a_policy_trigger_holds_open_after_a_release_until_the_hand_moved_away():
    """A policy that decides its own grasps (DexGrasp-VLA) is not run on the object it just let go:
    after the release the hand stays open until it is 5 cm from where it released, then the policy acts."""
    closer = _Closer()
    copilot = HandCopilot(HAND, closer, PolicyTrigger())
    assert np.allclose(copilot.act(_obs(0.04), _arm(False)), 0.7) and copilot.state == "grasping"
    assert np.allclose(copilot.act(_obs(0.04), _arm(True)), HAND.open_targets())  # released: open
    for dx in (0.0, 0.02, 0.04):  # the operator lifts away: still within 5 cm
        assert np.allclose(copilot.act(_obs(0.04, ee_x=dx), _arm(False)), HAND.open_targets()), dx
    assert np.allclose(copilot.act(_obs(0.04, ee_x=0.06), _arm(False)), 0.7)  # away: the policy acts again
    assert copilot.grasps == 2 and closer.resets == 2

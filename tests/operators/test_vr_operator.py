"""Simulated VR operator: the pick-and-place phases in order, human-like motion, and the mapping it
drives (its controller poses, mapped back, are where it wants the robot hand)."""

import numpy as np
import pytest

from pipeline.config import TeleopConfig
from pipeline.operators.vr_operator import SimulatedVROperator, VROperatorParams, sample_params
from pipeline.sim.hand import hand_spec
from pipeline.teleop.mapping import MappingLimits, RelativeMotionMapping
from pipeline.teleop.messages import OperatorView

HOME = np.array([0.05, 0.0, 0.22, 0.5, -0.5, 0.5, -0.5])
OBJECT = np.array([0.03, -0.08, 0.035, 1.0, 0.0, 0.0, 0.0])
REGION = (0.03, 0.13, 0.06)


def _run(variant="shared", params=VROperatorParams(tremor_m=0.0), max_s=30.0):
    """Drive the operator against an ideal robot (the hand is where the mapping puts it) and a
    hand that closes 1 s after the grasp phase starts; the object follows the hand once lifted."""
    op = SimulatedVROperator(params, hand_spec("xhand"), (0.066, 0.066, 0.07), np.random.default_rng(0), variant, arm_base_xy=(-0.32, 0.0))
    mapping = RelativeMotionMapping(MappingLimits.from_config(TeleopConfig()), 1 / op.rate_hz)
    ee, obj = HOME.copy(), OBJECT.copy()
    phases, poses, samples = [], [], []
    grasp_t = None
    offset = obj[:3] - ee[:3]  # object relative to the hand, frozen while the hand carries it
    while not op.done and op.t < max_s:
        closed = grasp_t is not None and op.t - grasp_t > 1.0
        view = OperatorView(op.t, ee, obj, REGION, hand_closed=closed and op.phase != "release", hand_open=not closed or op.phase == "release")
        s = op.read(view)
        samples.append(s)
        if op.phase == "grasp" and grasp_t is None:
            grasp_t = op.t
        if op.phase in ("release", "retreat", "watch"):
            grasp_t = None
        target = mapping.update(s.pose, s.buttons.engage, ee)
        if target is not None:
            ee = target
        if closed and op.phase in ("lift", "carry", "lower"):
            obj = obj.copy()
            obj[:3] = ee[:3] + offset
        else:
            offset = obj[:3] - ee[:3]
        phases.append(op.phase)
        poses.append(ee.copy())
    return op, phases, np.array(poses), samples, obj


def test_phases_run_in_order_and_the_object_lands_in_the_region():
    op, phases, poses, samples, obj = _run()
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ["start", "reach", "descend", "grasp", "lift", "carry", "lower", "release", "retreat", "watch", "done"]
    assert abs(obj[0] - REGION[0]) < REGION[2] and abs(obj[1] - REGION[1]) < REGION[2]
    assert op.attempts == 1 and not op.gave_up
    assert any(s.buttons.release for s in samples) and samples[-1].buttons.engage is False


def test_motion_is_smooth_and_human_paced():
    _, _, poses, samples, _ = _run()
    speed = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1) * 90
    assert speed.max() < 0.5  # m/s: within the mapping's limit, no jumps
    t = np.array([s.t for s in samples])
    assert np.allclose(np.diff(t), 1 / 90) and [s.seq for s in samples] == list(range(len(samples)))


def test_full_teleoperation_sends_finger_joints():
    _, phases, _, samples, _ = _run("full")
    hands = np.array([s.hand for s in samples])
    assert hands.shape[1] == 12
    grasp = [i for i, p in enumerate(phases) if p == "carry"]
    assert np.abs(hands[grasp[0]] - hands[0]).max() > 0.3  # closed while carrying
    assert np.abs(hands[-1] - hands[0]).max() < 1e-6  # open again at the end


def test_sampled_operators_differ_and_misjudge_sometimes():
    ranges = {"reaction_delay_s": (0.2, 0.45), "mean_speed_m_s": (0.12, 0.25), "overshoot": (0.0, 0.1),
              "position_error_m": (-0.008, 0.008), "misjudge_prob": 0.5, "misjudge_m": (0.02, 0.04),
              "tremor_m": (0.0005, 0.002), "tremor_hz": (6.0, 11.0)}  # fmt: skip
    ops = [sample_params(np.random.default_rng(i), ranges) for i in range(40)]
    assert len({o.reaction_delay_s for o in ops}) == 40
    misjudged = sum(o.misjudge_m > 0 for o in ops)
    assert 8 <= misjudged <= 32


def test_unknown_variant_is_an_error():
    with pytest.raises(ValueError, match="variant"):
        SimulatedVROperator(VROperatorParams(), hand_spec("xhand"), (0.05, 0.05, 0.05), np.random.default_rng(0), "both")

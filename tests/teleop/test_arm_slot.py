"""The arm slot: a policy drives, a scripted operator takes over mid-episode and hands back; provenance
and intervention flip at the right frames, and both events reach the session log and the dataset."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.config import SimConfig, TeleopConfig, replace
from pipeline.control.ik import ArmIK
from pipeline.control.slots import make_arm_policy, make_hand_policy
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.mcap_convert import session_frames
from pipeline.data.read import episode_rows
from pipeline.data.recording import arm_hand_schema_for
from pipeline.data.schema import ARM_SOURCE, INTERVENTION, Source
from pipeline.sessionlog.reader import read_events
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.teleop.arm_slot import OperatorArm, PolicyArm, TakeoverArm
from pipeline.teleop.copilot import HandCopilot, ProximityTrigger
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.messages import VR_RATE_HZ, Buttons, VRSample
from pipeline.teleop.session import run_session

TAKEOVER_TICK, HANDBACK_TICK, TICKS = 20, 50, 70


class ScriptedOperator:
    """Watches (not engaged) until the second VR sample of tick 20, then drives, lifting the
    controller 2 mm a sample, and presses handback on the first sample of tick 50."""

    rate_hz = VR_RATE_HZ

    def __init__(self) -> None:
        self.k = 0

    def read(self, view):
        k, self.k = self.k, self.k + 1
        engaged = 3 * TAKEOVER_TICK + 1 <= k < 3 * HANDBACK_TICK
        pose = np.array([0.0, 0.0, 1.0 + 0.002 * max(0, k - 3 * TAKEOVER_TICK), 1.0, 0.0, 0.0, 0.0])
        buttons = Buttons(engage=engaged, handback=k == 3 * HANDBACK_TICK)
        return VRSample(t=k / self.rate_hz, seq=k, pose=pose, buttons=buttons)


@pytest.fixture(scope="module")
def session(catalog, tmp_path_factory):
    sim = replace(SimConfig(), render=False)
    env = DexEnv(sim, catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=60))
    log = tmp_path_factory.mktemp("logs") / "takeover.mcap"
    try:
        obs, _ = env.reset(seed=5, options={"objects": [catalog.names("arm_train")[0]]})
        sweep = obs["arm_target"] + np.linspace(0.0, 0.25, TICKS)[:, None] * np.array([1.0, -0.5, 0.5, 0.0, 0.0, 0.0])
        policy = PolicyArm(make_arm_policy("replay", hand=env.hand, dt=env.dt, targets=sweep), sim.control_hz)
        operator = OperatorArm(ScriptedOperator(), ArmIK(sim.hand, 1 / VR_RATE_HZ), MappingLimits.from_config(TeleopConfig()),
                               obs["arm_target"], sim.control_hz)  # fmt: skip
        hand = HandCopilot(env.hand, make_hand_policy("force_adaptive", hand=env.hand, dt=env.dt), ProximityTrigger(env.hand, env.dt))
        with SessionRecorder(log, arm_joints=UR.JOINTS, hand_joints=[a.joint for a in env.hand.actuators],
                             fingers=env.hand.finger_names, cameras=(), metadata={"task": "takeover test"}) as rec:  # fmt: skip
            result = run_session(env, obs, TakeoverArm(policy, operator), hand, recorder=rec, max_time_s=TICKS / sim.control_hz)
    finally:
        env.close()
    return result, log, sim


def test_provenance_flips_at_the_takeover_and_the_handback(session):
    result, _, _ = session
    source = result.frames[ARM_SOURCE][:, 0]
    intervention = result.frames[INTERVENTION][:, 0]
    expected = np.full(TICKS, int(Source.POLICY))
    expected[TAKEOVER_TICK:HANDBACK_TICK] = int(Source.OPERATOR)
    np.testing.assert_array_equal(source, expected)
    np.testing.assert_array_equal(intervention, (expected == int(Source.OPERATOR)).astype(int))
    events = [(e["frame"], e["event"]) for e in result.meta["events"]]
    assert events == [(TAKEOVER_TICK, "takeover"), (HANDBACK_TICK, "handback")]


def test_the_operator_takes_over_from_where_the_policy_left_the_arm(session):
    result, _, _ = session
    arm = result.frames["action"][:, :6]
    jump = np.abs(arm[TAKEOVER_TICK] - arm[TAKEOVER_TICK - 1]).max()
    assert jump < 0.02, f"the arm jumped {jump:.3f} rad at the takeover"
    assert np.abs(arm[HANDBACK_TICK - 1] - arm[TAKEOVER_TICK]).max() > 0.005  # the operator moved it


def test_events_are_in_the_session_log_and_the_dataset(session, tmp_path):
    result, log, sim = session
    assert read_events(log) == [(pytest.approx(TAKEOVER_TICK / 30), "takeover"), (pytest.approx(HANDBACK_TICK / 30), "handback")]
    schema = arm_hand_schema_for(hand_spec(sim.hand), (), (sim.image_height, sim.image_width))
    converted, _ = session_frames(log, schema)
    np.testing.assert_array_equal(converted[INTERVENTION], result.frames[INTERVENTION])
    store = EpisodeStore(tmp_path / "staging", schema)
    meta = EpisodeMeta(index=0, source="policy", task="takeover test", object_name="x", seed=5, success=False, events=result.meta["events"])
    store.put(meta, result.frames)
    write_lerobot_dataset(store, tmp_path / "ds", "test/takeover", schema, progress=False)
    assert episode_rows(tmp_path / "ds")[0]["events"] == result.meta["events"]

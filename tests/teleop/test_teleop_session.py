"""The teleop loop end to end in arm mode: shared autonomy and full teleoperation pick-and-place, the
MCAP round trip, replay, the watchdog, and a live UDP client process driving the arm."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import TeleopConfig, replace
from pipeline.control.ik import ArmIK
from pipeline.data.mcap_convert import session_frames
from pipeline.data.recording import arm_hand_schema_for
from pipeline.data.schema import Source
from pipeline.rollout.pick_place import default_spec, run_pick_place
from pipeline.sessionlog.replay import ReplayInput
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.teleop.arm_slot import OperatorArm
from pipeline.teleop.copilot import OperatorHand
from pipeline.teleop.endpoint import UDPPoseEndpoint
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.messages import VR_RATE_HZ
from pipeline.teleop.session import run_session

LIMITS = MappingLimits.from_config(TeleopConfig())
OBJECT = "grey soda can"  # in the test catalog's arm_train split


def operator_arm(op, sim, obs, realtime=False) -> OperatorArm:
    return OperatorArm(op, ArmIK(sim.hand, 1 / VR_RATE_HZ), LIMITS, obs["arm_target"], sim.control_hz, realtime=realtime)


@pytest.fixture(scope="module")
def arm_object(catalog):
    names = catalog.names("arm_train")
    return OBJECT if OBJECT in names else names[0]


@pytest.fixture(scope="module")
def shared_session(sim, catalog, arm_object, tmp_path_factory):
    log = tmp_path_factory.mktemp("logs") / "shared.mcap"
    result = run_pick_place(sim, catalog, default_spec(0, "shared", arm_object, 7), LIMITS, 25.0, log_path=log)
    return result, log


def test_shared_autonomy_picks_and_places(shared_session):
    result, _ = shared_session
    m = result.meta
    assert m["success"] and m["operator_done"] and m["attempts"] == 1
    f = result.frames
    assert f["observation.state"].shape[1] == 18 and f["action"].shape == f["observation.state"].shape
    assert (f["provenance.arm_source"] == int(Source.OPERATOR)).all()
    assert (f["provenance.hand_source"] == int(Source.COPILOT)).all()
    # the copilot closed the hand during the session and opened it again at the end
    hand = f["action"][:, 6:]
    assert np.ptp(hand, axis=0).max() > 0.5 and np.allclose(hand[-1], hand[0], atol=1e-6)


def test_full_teleoperation_drives_the_fingers_from_the_stream(sim, catalog, arm_object):
    result = run_pick_place(sim, catalog, default_spec(1, "full", arm_object, 7), LIMITS, 25.0)
    assert result.meta["dof"] == 18 and result.meta["operator_done"]
    assert (result.frames["provenance.hand_source"] == int(Source.TELEOP)).all()
    assert np.ptp(result.frames["action"][:, 6:], axis=0).max() > 0.5


def test_log_converts_back_to_the_recorded_frames(shared_session, sim):
    result, log = shared_session
    from pipeline.sim.hand import hand_spec

    schema = arm_hand_schema_for(hand_spec(sim.hand), (), (sim.image_height, sim.image_width))
    frames, meta = session_frames(log, schema)
    assert set(frames) == set(result.frames)
    for key, value in result.frames.items():
        assert np.array_equal(frames[key], value), key
    assert meta["session"]["variant"] == "shared" and meta["session"]["task"].startswith("pick up the")


def test_a_rendered_session_logs_the_same_bytes_twice_and_converts_back(sim, catalog, arm_object, tmp_path):
    from pipeline.config import TeleopDemoConfig
    from pipeline.sessionlog.format import IMAGE_PSNR_BOUND_DB
    from pipeline.sessionlog.video import psnr
    from pipeline.sim.hand import hand_spec

    spec = default_spec(2, "full", arm_object, 11)
    logs = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    results = [run_pick_place(sim, catalog, spec, LIMITS, 1.0, log_path=log, render=True) for log in logs]
    assert logs[0].read_bytes() == logs[1].read_bytes()  # the log's clock is the spec's epoch, not the wall clock
    schema = arm_hand_schema_for(hand_spec(sim.hand), sim.cameras, (sim.image_height, sim.image_width))
    frames, meta = session_frames(logs[0], schema)
    assert meta["session"]["log.epoch"] == TeleopDemoConfig().log_epoch and set(frames) == set(results[0].frames)
    for key, value in results[0].frames.items():
        if key.startswith("observation.images."):  # the rendered camera frames, through H.264
            assert min(psnr(a, b) for a, b in zip(frames[key], value, strict=True)) >= IMAGE_PSNR_BOUND_DB, key
        else:
            assert frames[key].tobytes() == value.tobytes(), key


def test_replay_drives_the_arm_through_the_same_session(shared_session, sim, catalog, arm_object):
    result, log = shared_session
    spec = default_spec(0, "shared", arm_object, 7)
    from pipeline.control.slots import make_hand_policy
    from pipeline.seeding import derive_seed
    from pipeline.teleop.copilot import HandCopilot, ProximityTrigger

    env = DexEnv(replace(sim, render=False), catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=40))
    try:
        obs, _ = env.reset(seed=derive_seed(spec.seed, "scene"), options={"objects": [arm_object]})
        policy = make_hand_policy("force_adaptive", hand=env.hand, dt=env.dt, params=spec.controller)
        copilot = HandCopilot(env.hand, policy, ProximityTrigger(env.hand, env.dt))
        replayed = run_session(env, obs, operator_arm(ReplayInput(log), sim, obs), copilot, max_time_s=25.0)
    finally:
        env.close()
    assert np.array_equal(replayed.frames["action"], result.frames["action"])
    assert replayed.meta["success"]["placed"]


class _Dropout:
    """A still controller, engaged, whose stream goes silent for a while (a stale live stream)."""

    rate_hz = VR_RATE_HZ

    def __init__(self, pose, silent):
        self.pose, self.silent, self.k = pose, silent, 0

    def read(self, view):
        from pipeline.teleop.messages import Buttons, VRSample

        k, self.k = self.k, self.k + 1
        if self.silent[0] <= k < self.silent[1]:
            return None
        moved = self.pose.copy()
        moved[2] += 0.0005 * k  # slowly raise the hand
        return VRSample(t=k / self.rate_hz, seq=k, pose=moved, buttons=Buttons(engage=True))


def test_a_stale_stream_holds_the_arm_and_re_engaging_re_anchors(sim, catalog, arm_object):
    env = DexEnv(replace(sim, render=False), catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=40))
    try:
        obs, _ = env.reset(seed=3, options={"objects": [arm_object]})
        silent = (60, 150)  # input samples 60..149 missing: 1 s with no stream
        op = _Dropout(np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]), silent)
        result = run_session(env, obs, operator_arm(op, sim, obs), OperatorHand(), max_time_s=3.0)
    finally:
        env.close()
    assert result.meta["stale_samples"] == 90 and result.meta["anchors"] == 2
    q = result.frames["action"][:, :6]
    held = q[silent[0] // 3 + 2 : silent[1] // 3]
    assert np.abs(held - held[0]).max() < 1e-9  # nothing moves while the stream is stale
    assert np.abs(q[-1] - q[0]).max() > 0.01  # it moved before and after


def test_a_live_client_process_drives_the_arm_over_udp(sim, catalog, arm_object):
    env = DexEnv(replace(sim, render=False), catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=40))
    try:
        obs, _ = env.reset(seed=3, options={"objects": [arm_object]})
        with UDPPoseEndpoint(stale_s=0.1) as endpoint:
            client = subprocess.Popen(
                [sys.executable, "-m", "pipeline.teleop.client", "--port", str(endpoint.address[1]), "--hz", "90", "--seconds", "1.5", "--bad", "6"],
                cwd=Path(__file__).resolve().parents[2], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            )  # fmt: skip
            deadline = time.monotonic() + 20
            while endpoint.read() is None and time.monotonic() < deadline:  # the client process starts up
                time.sleep(0.01)
            result = run_session(env, obs, operator_arm(endpoint, sim, obs, realtime=True), OperatorHand(), max_time_s=2.5)
            client.communicate(timeout=20)
            stats = endpoint.stats()
    finally:
        env.close()
    assert stats["accepted"] >= 100 and stats["malformed"] + stats["out_of_range"] + stats["out_of_order"] == 6
    assert result.meta["stale_samples"] > 0 and stats["stale_events"] >= 1  # the stream ended before the session
    assert np.ptp(result.frames["action"][:, :6], axis=0).max() > 0.005  # the client's circle moved the arm

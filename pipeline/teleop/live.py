"""Drive the simulated arm from a live VR stream (UDP, see docs/teleop_protocol.md) or replay a
recorded session log, with the force-adaptive controller as hand copilot, recording to MCAP.

    python -m pipeline.teleop.live --object "red mug" --seconds 60 --log session.mcap
    python -m pipeline.teleop.live --replay data/teleop_demo/logs/shared_000000.mcap --log replayed.mcap

The live loop runs in real time (90 Hz input, 30 Hz sim); a stale stream (> teleop.stale_s) holds
the arm, and re-engaging re-anchors. At the end it prints the endpoint's counters (accepted and
rejected packets) and the task's success signals. In full teleoperation a datagram whose `hand` is
not the hand's joint count is rejected as malformed. However the session ends (its time is up, an
error, Ctrl-C, SIGTERM) the log is closed, so it keeps every tick recorded until then; the summary
record says why it ended (`log.error`).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from contextlib import ExitStack
from pathlib import Path

import pipeline  # noqa: F401  (sets MUJOCO_GL before mujoco is first imported)
from pipeline.config import replace
from pipeline.control.ik import ArmIK
from pipeline.control.slots import make_hand_policy
from pipeline.errors import DexcopilotError
from pipeline.params import load_params
from pipeline.paths import CATALOG
from pipeline.seeding import derive_seed
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.env import DexEnv, EnvOptions
from pipeline.sim.hand import hand_spec
from pipeline.sim.objects import load_catalog
from pipeline.teleop.arm_slot import OperatorArm
from pipeline.teleop.copilot import HandCopilot, OperatorHand, ProximityTrigger
from pipeline.teleop.mapping import MappingLimits
from pipeline.teleop.session import run_session


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", default="params.yaml", help="params file (teleop and sim sections)")
    ap.add_argument("--object", default=None, help="catalog object to pick (default: the first arm_train object; replay: the logged one)")
    ap.add_argument("--seconds", type=float, default=60.0, help="session length (s)")
    ap.add_argument("--port", type=int, default=None, help="UDP port (default: teleop.port)")
    ap.add_argument("--full", action="store_true", help="full teleoperation: the hand follows the stream's `hand` joints")
    ap.add_argument("--replay", type=Path, default=None, help="replay this session log instead of listening")
    ap.add_argument("--render", action="store_true", help="render and record the three cameras")
    ap.add_argument("--log", type=Path, default=None, help="record the session to this MCAP file")
    ap.add_argument("--seed", type=int, default=0, help="scene seed (replay: the logged one)")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, _terminated)  # unwind like Ctrl-C, so the log is closed
    try:
        with ExitStack() as stack:
            result, counters, obj = _session(args, stack)
        print(json.dumps({"object": obj, **result.meta, "endpoint": counters}, default=str))
        return 0
    except DexcopilotError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted; the session log {args.log} keeps what was recorded" if args.log else "interrupted", file=sys.stderr)
        return 130


def _terminated(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _session(args: argparse.Namespace, stack: ExitStack) -> tuple:
    """Run one live or replayed session; everything opened is closed by `stack`, the log included."""
    params = load_params(args.params)
    catalog = load_catalog(CATALOG)
    seed, obj = args.seed, args.object
    if args.replay is not None:
        from pipeline.sessionlog.reader import session_metadata
        from pipeline.sessionlog.replay import ReplayInput

        session = session_metadata(args.replay).get("session", {})
        obj, seed = obj or session.get("object"), int(session.get("seed", seed))
        args.full = args.full or session.get("variant") == "full"
        operator = ReplayInput(args.replay)
    else:
        from pipeline.teleop.endpoint import UDPPoseEndpoint

        n_hand = hand_spec(params.sim.hand).n_actuators if args.full else None  # a wrong-length hand is malformed
        port = params.teleop.port if args.port is None else args.port
        operator = stack.enter_context(UDPPoseEndpoint(port=port, stale_s=params.teleop.stale_s, n_hand=n_hand))
    obj = obj or catalog.names("arm_train")[0]
    env = DexEnv(replace(params.sim, render=args.render), catalog, EnvOptions(mode="arm", scene="pick_place", max_time_s=args.seconds + 5))
    stack.callback(env.close)
    obs, _ = env.reset(seed=derive_seed(seed, "scene"), options={"objects": [obj]})
    if args.full:
        hand = OperatorHand()
    else:
        hand = HandCopilot(env.hand, make_hand_policy("force_adaptive", hand=env.hand, dt=env.dt), ProximityTrigger(env.hand, env.dt))
    recorder = None
    if args.log is not None:
        from pipeline.sessionlog.format import utc_now
        from pipeline.sessionlog.recorder import SessionRecorder

        cams = tuple(c for c in env.sim.cameras if f"image_{c}" in obs)
        meta = {"object": obj, "seed": seed, "variant": "full" if args.full else "shared", "source": "replay" if args.replay else "live udp",
                "target_region": list(env.layout.target_region or ())}  # fmt: skip
        # a live session's log time is the wall clock: its epoch is when the session started
        recorder = stack.enter_context(SessionRecorder(args.log, arm_joints=UR.JOINTS, hand_joints=[a.joint for a in env.hand.actuators],
                                                       fingers=env.hand.finger_names, cameras=cams, metadata=meta,
                                                       epoch=utc_now()))  # fmt: skip
    if args.replay is None:
        print(f"listening on udp://{operator.address[0]}:{operator.address[1]} for {args.seconds:.0f} s (object: {obj})", flush=True)
    ik = ArmIK(params.sim.hand, 1.0 / operator.rate_hz)
    arm = OperatorArm(operator, ik, MappingLimits.from_config(params.teleop), obs["arm_target"], params.sim.control_hz,
                      realtime=args.replay is None)  # fmt: skip
    result = run_session(env, obs, arm, hand, recorder=recorder, max_time_s=args.seconds)
    if recorder is not None:
        recorder.close(dict(result.meta))
    counters = operator.stats() if hasattr(operator, "stats") else {}
    return result, counters, obj


if __name__ == "__main__":
    sys.exit(main())

"""Item 1: a live full-teleop session survives wrong-length hands, and a killed session keeps its log."""

from __future__ import annotations

import json
import signal
import socket
import time

import numpy as np

from pipeline.data.mcap_convert import session_frames
from pipeline.data.recording import arm_hand_schema_for
from pipeline.sessionlog.reader import session_metadata
from pipeline.sim.hand import hand_spec
from pipeline.teleop.endpoint import encode
from pipeline.teleop.messages import Buttons, VRSample

from faults import popen

POSE = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stream(port: int, seconds: float, bad_hands: tuple[int, ...] = (), n_hand: int = 12) -> None:
    """Valid 90 Hz samples (engaged, slowly rising) with a few datagrams whose hand has the wrong length."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0, k = time.monotonic(), 0
    while time.monotonic() - t0 < seconds:
        pose = POSE.copy()
        pose[2] += 0.0005 * k
        hand = np.full(bad_hands[k % len(bad_hands)] if bad_hands and k % 30 == 29 else n_hand, 0.2)
        sock.sendto(encode(VRSample(t=k / 90, seq=k, pose=pose, buttons=Buttons(engage=True), hand=hand)), ("127.0.0.1", port))
        k += 1
        time.sleep(1 / 90)
    sock.close()


def _wait_listening(proc, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "listening on" in line:
            return
        if proc.poll() is not None:
            raise AssertionError(f"live exited early: {proc.stderr.read()}")
    raise AssertionError("live never started listening")


def test_full_teleop_rejects_wrong_length_hands_and_keeps_going(project):
    port, log = _free_port(), project / "full.mcap"
    proc = popen(["-m", "pipeline.teleop.live", "--full", "--seconds", "3", "--port", str(port), "--log", str(log)], project)
    _wait_listening(proc)
    _stream(port, 2.5, bad_hands=(1, 3, 13))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    counters = json.loads(out.strip().splitlines()[-1])["endpoint"]
    assert counters["malformed"] >= 3 and counters["accepted"] > 100  # every bad hand counted, none crashed the loop
    assert session_metadata(log)["summary"]["log.n_ticks"] > 60


def test_sigterm_mid_session_keeps_everything_recorded(project):
    port, log = _free_port(), project / "killed.mcap"
    proc = popen(["-m", "pipeline.teleop.live", "--full", "--seconds", "60", "--port", str(port), "--log", str(log)], project)
    _wait_listening(proc)
    _stream(port, 2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "keeps what was recorded" in err
    meta = session_metadata(log)
    assert "KeyboardInterrupt" in meta["summary"]["log.error"]  # closed with a summary saying why
    schema = arm_hand_schema_for(hand_spec("xhand"), (), (96, 128))
    frames, info = session_frames(log, schema)
    ticks = meta["summary"]["log.n_ticks"]  # what the loop recorded before the signal (~60 in 2 s at 30 Hz, fewer on a loaded machine)
    assert not info["truncated"] and ticks >= 10 and len(frames["action"]) == ticks  # every recorded tick kept

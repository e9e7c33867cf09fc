"""Item 7: a damaged session log is reported as corrupt with the byte of its first bad record, apart
from a log that was never closed (a crash), which still reads up to its last whole chunk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.data.mcap_convert import session_frames
from pipeline.data.recording import arm_hand_schema_for
from pipeline.errors import DatasetError
from pipeline.sessionlog.reader import diagnose, main
from pipeline.sessionlog.recorder import SessionRecorder
from pipeline.sim import ur3e_constants as UR
from pipeline.sim.hand import hand_spec
from pipeline.teleop.messages import Buttons, VRSample

HAND = hand_spec("xhand")
SCHEMA = arm_hand_schema_for(HAND, (), (96, 128))


def write_log(path: Path, ticks: int = 90) -> None:
    """A closed log of `ticks` 30 Hz ticks in many small chunks."""
    gen = np.random.default_rng(0)
    with SessionRecorder(path, arm_joints=UR.JOINTS, hand_joints=[a.joint for a in HAND.actuators], fingers=HAND.finger_names,
                         cameras=(), metadata={"task": "t"}, chunk_bytes=32 * 1024) as rec:  # fmt: skip
        for k in range(ticks):
            t = k / 30
            obs = {"arm_qpos": gen.normal(size=6), "hand_qpos": gen.normal(size=12), "hand_effort": gen.normal(size=12),
                   "ee_pose": np.array([0, 0, 0.2, 1, 0, 0, 0.0]), "ee_command": np.array([0, 0, 0.21, 1, 0, 0, 0.0]), "object_pose": np.array([0, 0, 0, 1, 0, 0, 0.0]),
                   "tactile_raw": gen.normal(size=(5, 10, 12, 3)).astype(np.float32), "tactile_force": np.zeros((5, 3), np.float32),
                   "tactile_slip": np.zeros(5, np.float32)}  # fmt: skip
            for j in range(3):
                rec.vr_sample(t + j / 90, VRSample(t=t, seq=3 * k + j, pose=np.array([0, 0, 1, 1, 0, 0, 0.0]), buttons=Buttons()))
                rec.arm_command(t + j / 90, obs["arm_qpos"], None, False)
            rec.tick(t, obs, obs["arm_qpos"], obs["hand_qpos"], 4, 3, False)


@pytest.mark.parametrize("where", [0.1, 0.3, 0.5, 0.7, 0.9])  # a flip that breaks zstd read as "truncated" before
def test_a_flipped_byte_is_corruption_with_its_offset(tmp_path, capsys, where):
    log = tmp_path / "s.mcap"
    write_log(log)
    data = bytearray(log.read_bytes())
    data[int(len(data) * where)] ^= 0xFF
    log.write_bytes(bytes(data))
    kind, offset, why = diagnose(log)
    assert kind == "corrupt" and 0 < offset <= int(len(data) * where), why
    with pytest.raises(DatasetError, match=rf"corrupt session log: the record at byte {offset} is damaged.*not a session that was never closed"):
        session_frames(log, SCHEMA)
    assert main([str(log)]) == 1 and "corrupt" in capsys.readouterr().err


def test_a_log_cut_off_by_a_crash_reads_up_to_its_last_whole_chunk(tmp_path, capsys):
    log = tmp_path / "s.mcap"
    write_log(log)
    data = log.read_bytes()
    log.write_bytes(data[: int(len(data) * 0.6)])
    assert diagnose(log)[0] == "truncated"
    frames, meta = session_frames(log, SCHEMA)
    assert meta["truncated"] and 20 < len(frames["action"]) < 90
    assert main([str(log)]) == 0 and "TRUNCATED" in capsys.readouterr().out

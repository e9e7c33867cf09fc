"""Video datasets keep every frame: a slow encoder must not drop one (LeRobot's streaming encoder drops
frames when its queue is full, shifting every later image against its row), and validation catches a
video file that lost frames."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from data_helpers import episode_meta, synthetic_frames

from pipeline.data.episodes import EpisodeStore
from pipeline.data.lerobot_writer import write_lerobot_dataset
from pipeline.data.recording import hand_vla_demos_schema_for
from pipeline.data.schema import Source, image_key
from pipeline.data.validate import validate_dataset
from pipeline.errors import DatasetError
from pipeline.sim.hand import hand_spec

FRAMES = 36  # more than LeRobot's default encoder queue (30)


@pytest.fixture()
def slow_encoder(monkeypatch):
    """Each frame takes the encoder thread 0.15 s, longer than LeRobot's 0.1 s wait on a full queue."""
    from lerobot.datasets import video_utils

    init = video_utils._CameraEncoderThread.__init__

    def slow_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        fast = self.frame_queue

        class Slow:
            def get(self_, *a, **kw):
                item = fast.get(*a, **kw)
                time.sleep(0.15)
                return item

            def __getattr__(self_, name):
                return getattr(fast, name)

        self.frame_queue = Slow()

    monkeypatch.setattr(video_utils._CameraEncoderThread, "__init__", slow_init)


def _staged(root: Path) -> tuple[EpisodeStore, object]:
    schema = hand_vla_demos_schema_for(hand_spec("xhand"), "wrist", (24, 32))
    store = EpisodeStore(root / "staging", schema)
    frames = synthetic_frames(schema, FRAMES, int(Source.POLICY), seed=0)
    frames[image_key("wrist")] = np.random.default_rng(0).integers(0, 255, (FRAMES, 24, 32, 3), dtype=np.uint8)
    store.put(episode_meta(0, "controller"), frames)
    return store, schema


def test_a_slow_encoder_loses_no_frame(tmp_path, slow_encoder):
    store, schema = _staged(tmp_path)
    out = write_lerobot_dataset(store, tmp_path / "ds", "dexcopilot/video_test", schema, progress=False)
    assert validate_dataset(out, "dexcopilot/video_test", schema)["frames"] == FRAMES


def test_validation_names_a_video_that_lost_frames(tmp_path, slow_encoder, monkeypatch):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    create = LeRobotDataset.create.__func__

    def lossy(cls, *args, **kwargs):  # LeRobot's default queue: the encoder drops frames
        return create(cls, *args, **(kwargs | {"encoder_queue_maxsize": 30}))

    monkeypatch.setattr(LeRobotDataset, "create", classmethod(lossy))
    store, schema = _staged(tmp_path)
    out = write_lerobot_dataset(store, tmp_path / "ds", "dexcopilot/video_test", schema, progress=False)
    with pytest.raises(DatasetError, match=r"video frames for 36 dataset frames .*dropped frames"):
        validate_dataset(out, "dexcopilot/video_test", schema)


_WRITE_TWO_EPISODES = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from test_data_video_frames import _staged
from data_helpers import episode_meta
from pipeline.data.lerobot_writer import write_lerobot_dataset
store, schema = _staged(Path(sys.argv[1]))
store.put(episode_meta(1, "controller"), store.load(0).frames)
write_lerobot_dataset(store, Path(sys.argv[1]) / "ds", "dexcopilot/video_test", schema, progress=False)
"""


def test_video_writing_prints_no_encoder_chatter(tmp_path):
    """SVT-AV1 prints ~20 lines of its settings for every video it encodes, and libav a line for every chunk
    file LeRobot concatenates, unless told otherwise (the writer's `_quiet_encoders`): a full `dvc repro`
    printed ~12,000 of them. In a subprocess: both are process-wide, and SVT reads its level from the
    environment, which must not already hold SVT_LOG."""
    env = {k: v for k, v in os.environ.items() if k != "SVT_LOG"}
    root = Path(__file__).resolve().parents[2]
    run = subprocess.run([sys.executable, "-c", _WRITE_TWO_EPISODES, str(tmp_path), str(Path(__file__).parent)],
                         check=True, env=env, cwd=root, capture_output=True, text=True)  # fmt: skip
    assert len(list((tmp_path / "ds").rglob("*.mp4"))) == 1  # two episodes' videos concatenated into one chunk file
    output = run.stdout + run.stderr
    assert "Svt[info]" not in output and "moov atom" not in output, output[:400]

"""The hand_demos schema: shapes, units and names from the hand model, provenance, clear frame errors."""

import numpy as np
import pytest
from data_helpers import synthetic_frames

from pipeline.data.recording import hand_demos_schema_for
from pipeline.data.schema import (
    HAND_SOURCE,
    SCHEMA_VERSION,
    DatasetSchema,
    Source,
    camera_feature,
    hand_demos_schema,
    joint_vector,
    source_feature,
    tactile_features,
)
from pipeline.errors import DatasetError
from pipeline.sim.hand import hand_spec

XHAND_JOINTS = [a.joint for a in hand_spec("xhand").actuators]


def test_xhand_schema_has_the_data_contract_shapes(schema):
    lf = schema.lerobot_features()
    expected = {
        "observation.state": (12,), "observation.effort": (12,), "observation.tactile.raw": (5, 10, 12, 3),
        "observation.tactile.force": (5, 3), "observation.tactile.slip": (5,), "action": (12,), HAND_SOURCE: (1,),
    }  # fmt: skip
    assert {k: v["shape"] for k, v in lf.items()} == expected
    assert all(v["dtype"] == "float32" for k, v in lf.items() if k != HAND_SOURCE)
    assert lf[HAND_SOURCE]["dtype"] == "int64"
    assert lf["observation.state"]["names"] == [f"hand.{j}" for j in XHAND_JOINTS]
    assert lf["action"]["names"] == lf["observation.state"]["names"]
    assert lf["observation.tactile.slip"]["names"] == ["thumb", "index", "middle", "ring", "little"]
    assert (schema.name, schema.version) == ("hand_demos", SCHEMA_VERSION)
    assert schema["observation.effort"].unit == "N m" and schema["observation.tactile.slip"].unit == "m/s"
    assert not schema.has_videos


def test_another_hand_gets_its_own_dimensions():
    coupled = hand_demos_schema_for(hand_spec("coupled6"))
    assert coupled["observation.state"].shape == (6,) and coupled["action"].shape == (6,)
    small = hand_demos_schema(["a", "b"], ["thumb", "index"], taxel_grid=(4, 6))
    assert small["observation.tactile.raw"].shape == (2, 4, 6, 3)
    assert small["observation.tactile.force"].shape == (2, 3)


def test_an_arm_hand_schema_is_a_composition_of_builders():
    arm = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]
    state = joint_vector("observation.state", arm, "arm.", "rad", "arm joint positions")
    tactile = tactile_features(["thumb"], 10, 12)
    features = (state, camera_feature("wrist", 96, 128), *tactile, source_feature("arm"), source_feature("hand"))
    s = DatasetSchema("arm_hand_demo", 1, features)
    assert s.has_videos
    assert s["observation.images.wrist"].lerobot() == {
        "dtype": "video",
        "shape": (96, 128, 3),
        "names": ["height", "width", "channels"],
    }
    assert s["observation.state"].names[0] == "arm.shoulder_pan"
    assert {"provenance.arm_source", "provenance.hand_source"} <= set(s.keys)


def test_provenance_is_neither_a_policy_input_nor_an_action(schema):
    """LeRobot maps `action*` keys to policy outputs and `observation*` to inputs; provenance must be neither."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    policy = dataset_to_policy_features(schema.lerobot_features())
    assert HAND_SOURCE not in policy
    assert policy["action"].shape == (12,)


def test_source_parsing():
    assert Source.parse("teleop") is Source.TELEOP
    assert Source.parse(0) is Source.CONTROLLER
    assert Source.parse(Source.COPILOT).label == "copilot"
    with pytest.raises(DatasetError, match="unknown action source 'human'.*controller \\(0\\)"):
        Source.parse("human")


def test_bad_schemas_are_rejected():
    with pytest.raises(DatasetError, match="duplicate feature keys"):
        DatasetSchema("x", 1, (source_feature("hand"), source_feature("hand")))
    with pytest.raises(DatasetError, match="LeRobot's own"):
        DatasetSchema("x", 1, (joint_vector("timestamp", ["a"], "hand.", "s", "t"),))
    with pytest.raises(DatasetError, match="must be bare"):
        joint_vector("action", ["hand/thumb_rot"], "hand.", "rad", "targets")


def test_check_frames_normalises_scalars_and_names_bad_features(schema):
    frames = synthetic_frames(schema, 6, Source.TELEOP, seed=0)
    frames[HAND_SOURCE] = frames[HAND_SOURCE][:, 0]  # (T,) is accepted for a (1,) feature
    assert schema.check_frames(frames, "ep")[HAND_SOURCE].shape == (6, 1)

    wrong_dtype = {**frames, "action": frames["action"].astype(np.float64)}
    with pytest.raises(DatasetError, match="episode 4: feature 'action' has dtype float64.*float32"):
        schema.check_frames(wrong_dtype, "episode 4")
    wrong_shape = {**frames, "observation.tactile.force": np.zeros((6, 4, 3), np.float32)}
    with pytest.raises(DatasetError, match="'observation.tactile.force' has per-frame shape \\(4, 3\\).*\\(5, 3\\)"):
        schema.check_frames(wrong_shape, "episode 4")
    missing = {k: v for k, v in frames.items() if k != "observation.effort"}
    with pytest.raises(DatasetError, match="missing \\['observation.effort'\\]"):
        schema.check_frames(missing, "episode 4")
    ragged = {**frames, "action": frames["action"][:5]}
    with pytest.raises(DatasetError, match="same number of frames"):
        schema.check_frames(ragged, "episode 4")

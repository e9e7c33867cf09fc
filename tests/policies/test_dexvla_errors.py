"""A missing or misnamed feature, or a bad config value, fails early with a message naming what is wrong."""

from __future__ import annotations

import pytest
from dexvla_helpers import policy_features, random_batch
from lerobot.policies.factory import make_policy

from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy, MissingFeatureError


def test_tactile_config_on_a_dataset_without_tactile_names_the_key(tiny, bare_dataset) -> None:
    with pytest.raises(MissingFeatureError, match=r"observation\.tactile\.force") as err:
        make_policy(tiny(tactile="force"), ds_meta=bare_dataset.meta)
    assert "tactile='force'" in str(err.value) and "observation.state" in str(err.value)


def test_spatial_tactile_needs_the_latent_feature(tiny) -> None:
    inputs, outputs, names = policy_features()
    del inputs["observation.tactile.latent"]
    with pytest.raises(MissingFeatureError, match=r"observation\.tactile\.latent"):
        DexVLAPolicy(tiny(input_features=inputs, output_features=outputs, tactile="force_spatial"))


def test_misnamed_camera_lists_the_cameras_the_dataset_has(tiny, armhand_dataset) -> None:
    with pytest.raises(MissingFeatureError, match="wrist_cam") as err:
        make_policy(tiny(cameras=["wrist_cam"]), ds_meta=armhand_dataset.meta)
    assert "observation.images.wrist_cam" in str(err.value) and "scene_left, wrist" in str(err.value)


def test_enhancement_on_a_hand_only_dataset_explains_the_split(tiny, hand_dataset) -> None:
    with pytest.raises(ConfigError, match=r"arm=0, hand=12"):
        make_policy(tiny(feature_enhancement=True), ds_meta=hand_dataset.meta)


def test_enhancement_with_unprefixed_action_names_names_them(tiny) -> None:
    inputs, outputs, names = policy_features(tactile=False)
    names[0] = "shoulder_pan"
    with pytest.raises(ConfigError, match="shoulder_pan"):
        DexVLAPolicy(
            tiny(
                input_features=inputs,
                output_features=outputs,
                action_feature_names=names,
                feature_enhancement=True,
            )
        )


def test_enhancement_without_action_names_says_where_they_come_from(tiny) -> None:
    inputs, outputs, _ = policy_features(tactile=False)
    with pytest.raises(ConfigError, match="action_feature_names"):
        DexVLAPolicy(tiny(input_features=inputs, output_features=outputs, feature_enhancement=True))


def test_batch_missing_a_configured_key_names_it(tiny) -> None:
    inputs, outputs, names = policy_features()
    policy = DexVLAPolicy(tiny(input_features=inputs, output_features=outputs, tactile="force"))
    batch = random_batch(policy.config, 2)
    del batch["observation.tactile.force"]
    with pytest.raises(MissingFeatureError, match=r"observation\.tactile\.force"):
        policy.forward(batch)
    with pytest.raises(MissingFeatureError, match=r"observation\.tactile\.force"):
        policy.predict_action_chunk(batch)


def test_batch_without_language_tokens_says_to_use_the_preprocessor(tiny) -> None:
    inputs, outputs, _ = policy_features(tactile=False)
    policy = DexVLAPolicy(tiny(input_features=inputs, output_features=outputs))
    batch = random_batch(policy.config, 2)
    del batch["observation.language.tokens"]
    with pytest.raises(MissingFeatureError, match="preprocessor"):
        policy.forward(batch)


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("tactile", "spatial", "tactile='spatial'"),
        ("tactile_routing", "gated", "tactile_routing='gated'"),
        ("n_action_steps", 99, "n_action_steps=99"),
        ("num_inference_steps", 0, "num_inference_steps=0"),
        ("dim_model", 30, "dim_model=30"),
        ("enhancement_lambda", -1.0, "enhancement_lambda"),
    ],
)
def test_bad_config_values_are_rejected_when_built(field, value, match) -> None:
    with pytest.raises(ConfigError, match=match):
        DexVLAConfig(device="cpu", **{field: value})


def test_no_inputs_at_all_is_an_error(tiny) -> None:
    inputs, outputs, _ = policy_features(tactile=False)
    with pytest.raises(ConfigError, match="selects no inputs"):
        DexVLAPolicy(
            tiny(
                input_features=inputs,
                output_features=outputs,
                cameras=[],
                use_state=False,
                use_language=False,
            )
        )

"""The base model: multi-embodiment pretraining in one padded [arm | hand] layout, and SFT from it."""

from __future__ import annotations

import json

import pytest
import torch
from conftest import TINY  # the test-size DexVLA (a module-scoped fixture cannot take `tiny`)

from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy
from pipeline.policies.pretrain import EMBODIMENTS_FILE, base_layout, frame_weighted, layout_offset, pad, pretrain
from pipeline.policies.train import train


def _datasets(hand_dataset, armhand_dataset):
    return [(hand_dataset.root, hand_dataset.repo_id), (armhand_dataset.root, armhand_dataset.repo_id)]


@pytest.fixture(scope="module")
def base(tmp_path_factory, hand_dataset, armhand_dataset):
    out = tmp_path_factory.mktemp("base")
    summary = pretrain(DexVLAConfig(**TINY, tactile="none"), _datasets(hand_dataset, armhand_dataset), out, steps=12, batch_size=8,
                       log_every=6, progress=False)  # fmt: skip
    return out, summary


def test_layout_pads_hands_after_the_arm():
    assert layout_offset(["hand.a", "hand.b"]) == 6 and layout_offset(["arm.a", "hand.b"]) == 0
    x = torch.arange(1.0, 4.0)[None]
    assert pad(x, 6, 10).tolist() == [[0, 0, 0, 0, 0, 0, 1, 2, 3, 0]]


def test_validation_weighs_embodiments_by_their_held_out_frames():
    # 2 episodes of a hand the scripted expert rarely grasps with must not dominate 200 of another
    assert frame_weighted({"handheld_xhand": (0.1, 900), "handheld_coupled6": (16.9, 100)}) == pytest.approx(1.78)
    assert frame_weighted({}) is None and frame_weighted({"a": (1.0, 0)}) is None


def test_pretraining_mixes_embodiments_and_saves_a_loadable_policy(base):
    out, summary = base
    assert summary["layout_width"] == 18 and summary["steps"] == 12
    per = {e["offset"]: e for e in summary["embodiments"]}
    assert per[6]["dims"] == 12 and per[0]["dims"] == 18 and per[0]["processors_saved"]
    assert per[6]["batches_drawn"] + per[0]["batches_drawn"] == 12 and min(per[6]["batches_drawn"], per[0]["batches_drawn"]) > 0
    assert per[6]["cameras"] == ["observation.images.wrist"] and len(per[0]["cameras"]) == 2
    # the headline validation loss weighs each embodiment by its held-out frames
    by = summary["val_loss_by_embodiment"]
    frames = {e["root"].rsplit("/", 1)[-1]: e["val_frames"] for e in summary["embodiments"]}
    assert set(by) == set(frames) and min(frames.values()) > 0
    assert summary["val_loss"] == pytest.approx(frame_weighted({k: (by[k], frames[k]) for k in by}), abs=1e-3)
    policy = DexVLAPolicy.from_pretrained(out / "pretrained_model")
    assert policy.config.allow_missing_cameras and policy.config.output_features["action"].shape == (18,)
    assert json.loads((out / "pretrained_model" / EMBODIMENTS_FILE).read_text())["layout_width"] == 18
    # a hand-only batch (no scene camera) still gives a chunk: the missing camera contributes no tokens
    batch = {"observation.state": torch.zeros(2, 18), "observation.images.wrist": torch.zeros(2, 3, 24, 32),
             "observation.language.tokens": torch.ones(2, 3, dtype=torch.long),
             "observation.language.attention_mask": torch.ones(2, 3, dtype=torch.bool)}  # fmt: skip
    assert policy.predict_action_chunk(batch).shape == (2, 6, 18)


def test_sft_in_the_base_layout_loads_everything_but_tactile(base, tiny, hand_dataset, tmp_path):
    out, _ = base
    layout = base_layout(out / "pretrained_model")
    assert layout == {"padded_dim": 18, "embodiment_offset": 6}
    cfg = tiny(tactile="force", cameras=["wrist"], freeze_vision=True, **layout)
    result = train(cfg, hand_dataset, tmp_path / "sft", steps=4, batch_size=8, val_episodes=1, log_every=2,
                   init_from=out / "pretrained_model", progress=False)  # fmt: skip
    new = {n.split(".")[1] for n in result.init.new}
    assert new == {"tactile_encoder"}, result.init.new  # uniform routing has no weights; state projection and action layers carry over
    assert any(n.startswith("model.state_proj") for n in result.init.loaded) and result.data_path == "image_tokens"
    policy = DexVLAPolicy.from_pretrained(result.pretrained_dir)
    batch = {"observation.state": torch.zeros(1, 12), "observation.images.wrist": torch.zeros(1, 3, 24, 32),
             "observation.tactile.force": torch.zeros(1, 5, 3), "observation.language.tokens": torch.ones(1, 3, dtype=torch.long),
             "observation.language.attention_mask": torch.ones(1, 3, dtype=torch.bool)}  # fmt: skip
    assert policy.predict_action_chunk(batch).shape == (1, 6, 12)  # the hand's own dims come back


def test_padded_loss_covers_only_the_embodiments_slots(tiny, hand_dataset):
    from lerobot.policies.factory import make_policy

    cfg = tiny(tactile="none", cameras=["wrist"], padded_dim=18, embodiment_offset=6)
    policy = make_policy(cfg, ds_meta=hand_dataset.meta)
    model = policy.model
    actions = torch.randn(2, 6, 12)
    padded = model.pad(actions)
    assert padded.shape == (2, 6, 18) and torch.equal(padded[..., 6:], actions) and not padded[..., :6].any()
    assert torch.equal(model.unpad(padded), actions)


def test_a_layout_that_does_not_fit_is_an_error(tiny, armhand_dataset):
    from lerobot.policies.factory import make_policy

    with pytest.raises(ConfigError, match="do not fit padded_dim=18"):
        make_policy(tiny(tactile="none", padded_dim=18, embodiment_offset=6), ds_meta=armhand_dataset.meta)
    with pytest.raises(ConfigError, match="an offset needs a padded_dim"):
        tiny(embodiment_offset=6)


def test_the_base_reads_no_tactile(tiny, hand_dataset, armhand_dataset, tmp_path):
    with pytest.raises(ConfigError, match="reads no tactile"):
        pretrain(tiny(tactile="force"), _datasets(hand_dataset, armhand_dataset), tmp_path, steps=1)
    with pytest.raises(ConfigError, match="no dataset fills the 18-dim layout from offset 0"):
        pretrain(tiny(tactile="none"), [(hand_dataset.root, hand_dataset.repo_id)], tmp_path, steps=1, progress=False)

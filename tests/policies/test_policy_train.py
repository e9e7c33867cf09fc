"""The training entry point: seeded, resumable, validated on held-out episodes, and SFT from a base checkpoint."""

from __future__ import annotations

import csv
import json
import logging
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from pipeline.errors import ConfigError
from pipeline.policies.dexvla import DexVLAPolicy
from pipeline.policies.dexvla.finetune import init_from_base
from pipeline.policies.train import split_episodes, train


def _weights(run: Path) -> dict[str, torch.Tensor]:
    return load_file(str(run / "pretrained_model" / "model.safetensors"))


def _curve(run: Path) -> list[dict[str, str]]:
    with (run / "train_curve.csv").open() as f:
        return list(csv.DictReader(f))


def test_loss_falls_and_outputs_are_written_for_dvc(tiny, hand_dataset, tmp_path) -> None:
    config = tiny(tactile="force_spatial", cameras=["wrist"], optimizer_lr=3e-3)
    result = train(
        config,
        hand_dataset,
        tmp_path / "run",
        steps=40,
        batch_size=12,
        val_episodes=1,
        log_every=8,
        progress=False,
    )
    rows = _curve(tmp_path / "run")
    assert [int(r["step"]) for r in rows] == [8, 16, 24, 32, 40]
    assert float(rows[-1]["train_loss"]) < 0.75 * float(rows[0]["train_loss"])
    assert float(rows[-1]["val_loss"]) < float(rows[0]["val_loss"])
    assert all(r["val_loss"] not in ("", None) for r in rows)
    summary = json.loads((tmp_path / "run" / "train_summary.json").read_text())
    assert (
        summary["steps"] == 40
        and summary["val_episodes"] == result.val_episodes
        and summary["samples_per_s"] > 0
    )
    policy = DexVLAPolicy.from_pretrained(result.pretrained_dir)  # the final model loads on its own
    assert (
        policy.config.tactile == "force_spatial" and policy.config.action_feature_names[0] == "hand.thumb_rot"
    )


def test_validation_holds_out_whole_episodes() -> None:
    train_eps, val_eps = split_episodes(10, 3, seed=0)
    assert (
        len(val_eps) == 3
        and not set(train_eps) & set(val_eps)
        and sorted(train_eps + val_eps) == list(range(10))
    )
    assert split_episodes(10, 3, seed=0) == (train_eps, val_eps) and split_episodes(10, 3, seed=1) != (
        train_eps,
        val_eps,
    )
    assert split_episodes(5, [4, 0], seed=0) == ([1, 2, 3], [0, 4])
    with pytest.raises(ConfigError):
        split_episodes(3, 3, seed=0)
    with pytest.raises(ConfigError):
        split_episodes(3, [7], seed=0)


def test_same_seed_same_model_other_seed_other_model(tiny, hand_dataset, tmp_path) -> None:
    config = tiny(tactile="force", cameras=["wrist"])
    args = dict(steps=4, batch_size=8, val_episodes=1, progress=False)
    train(config, hand_dataset, tmp_path / "a", seed=3, **args)
    train(config, Path(hand_dataset.root), tmp_path / "b", repo_id=hand_dataset.repo_id, seed=3, **args)  # by path
    train(config, hand_dataset, tmp_path / "c", seed=4, **args)
    a, b, c = _weights(tmp_path / "a"), _weights(tmp_path / "b"), _weights(tmp_path / "c")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)
    assert _curve(tmp_path / "a") == _curve(tmp_path / "b")


def test_resume_after_a_crash_reproduces_the_uninterrupted_run(tiny, hand_dataset, tmp_path) -> None:
    config = tiny(tactile="force", cameras=["wrist"], dropout=0.1)  # dropout and augmentation use the RNG too
    args = dict(
        steps=6, batch_size=8, val_episodes=1, checkpoint_every=3, log_every=1, seed=5, progress=False
    )
    full = tmp_path / "full"
    train(config, hand_dataset, full, **args)
    assert sorted(p.name for p in (full / "checkpoints").iterdir()) == ["000003", "000006", "last"]

    crashed = tmp_path / "crashed"  # what a run killed during step 4..6 leaves behind
    shutil.copytree(full, crashed, symlinks=True)
    shutil.rmtree(crashed / "checkpoints" / "000006")
    shutil.rmtree(crashed / "pretrained_model")
    (crashed / "checkpoints" / "last").unlink()
    (crashed / "checkpoints" / "last").symlink_to("000003")
    train(config, hand_dataset, crashed, resume=True, **args)

    a, b = _weights(full), _weights(crashed)
    assert all(torch.equal(a[k], b[k]) for k in a), "weights after resume differ from the uninterrupted run"
    assert _curve(full) == _curve(crashed)


def test_sft_loads_trunk_and_encoders_and_reports_fresh_heads(
    tiny, armhand_dataset, hand_dataset, tmp_path, caplog
) -> None:
    base = tmp_path / "base"
    train(
        tiny(cameras=["wrist"], tactile="force_spatial"),
        armhand_dataset,
        base,
        steps=2,
        batch_size=8,
        progress=False,
    )
    base_weights = _weights(base)

    # Same robot, enhancement switched on: only the enhancement and the fused condition projection are new.
    enhanced = DexVLAPolicy.from_pretrained(base / "pretrained_model")  # a quick way to a matching config
    enhanced.config.feature_enhancement = True
    enhanced = DexVLAPolicy(enhanced.config)
    with caplog.at_level(logging.INFO, logger="pipeline.policies.dexvla.finetune"):
        report = init_from_base(enhanced, base, "dexvla")
    new_modules = {".".join(k.split(".")[:2]) for k in report.new}
    assert new_modules == {"model.feature_enhancement", "model.condition_proj"}
    assert "shape (32, 32) in base, (32, 96) here" in report.new["model.condition_proj.weight"]
    state = enhanced.state_dict()
    assert all(torch.equal(state[k], base_weights[k]) for k in report.loaded)
    assert any(k.startswith("model.trunk.") for k in report.loaded)
    assert any(k.startswith("model.camera_encoders.wrist.") for k in report.loaded)
    assert (
        "new (fresh init): model.condition_proj.weight" in caplog.text and "loaded from base:" in caplog.text
    )

    # Hand-only SFT through the entry point: the state and action projections change shape.
    result = train(
        tiny(cameras=["wrist"], tactile="force_spatial"),
        hand_dataset,
        tmp_path / "sft",
        steps=1,
        batch_size=8,
        init_from=base,
        progress=False,
    )
    assert result.init is not None
    assert {
        "model.state_proj.weight",
        "model.action_expert.action_in_proj.weight",
        "model.action_expert.action_out_proj.weight",
    } <= set(result.init.new)
    assert "model.language_encoder.token_embedding.weight" in result.init.loaded
    saved = json.loads((tmp_path / "sft" / "init_report.json").read_text())
    assert saved["loaded"] == result.init.loaded and saved["new"] == result.init.new


def test_init_from_a_folder_without_a_checkpoint_is_a_clear_error(tiny, hand_dataset, tmp_path) -> None:
    with pytest.raises(ConfigError, match="no policy checkpoint"):
        train(
            tiny(cameras=["wrist"]),
            hand_dataset,
            tmp_path / "x",
            steps=1,
            batch_size=4,
            init_from=tmp_path,
            progress=False,
        )


def test_in_memory_action_chunks_equal_lerobot_delta_timestamps(tiny, armhand_dataset) -> None:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from pipeline.policies.dexvla.action_chunks import ActionChunkDataset

    config = tiny(chunk_size=10)  # longer than the tail of an episode, so padding shows
    episodes = [1, 4]
    reference = LeRobotDataset(
        armhand_dataset.repo_id,
        root=armhand_dataset.root,
        episodes=episodes,
        video_backend="pyav",
        delta_timestamps=resolve_delta_timestamps(config, armhand_dataset.meta),
    )
    fast = ActionChunkDataset(
        LeRobotDataset(
            armhand_dataset.repo_id, root=armhand_dataset.root, episodes=episodes, video_backend="pyav"
        ),
        config.action_delta_indices,
    )
    assert len(fast) == len(reference) == 48
    for i in (0, 13, 23, 24, 40, 47):
        a, b = reference[i], fast[i]
        assert torch.equal(a["action"], b["action"]) and torch.equal(a["action_is_pad"], b["action_is_pad"])
        assert torch.equal(a["observation.state"], b["observation.state"]) and a["task"] == b["task"]
    assert fast[47]["action_is_pad"].sum() == 9


def test_best_validation_loss_is_kept_not_the_last(tiny, hand_dataset, tmp_path) -> None:
    """The hand_vla selection rule: the weights at the lowest validation loss of the curve are the model.
    A learning rate far too high makes the last row worse than an earlier one."""
    config = tiny(tactile="force", cameras=["wrist"], optimizer_lr=3e-1, scheduler_warmup_steps=0)
    result = train(config, hand_dataset, tmp_path / "run", steps=24, batch_size=12, val_episodes=1, log_every=4,
                   keep="best_val", val_max_batches=None, progress=False)  # fmt: skip
    rows = _curve(tmp_path / "run")
    best = min(rows, key=lambda r: float(r["val_loss"]))
    summary = json.loads((tmp_path / "run" / "train_summary.json").read_text())
    assert summary["keep"] == "best_val" and summary["kept_step"] == int(best["step"])
    assert result.val_loss == pytest.approx(float(best["val_loss"]), rel=1e-4)
    best_weights = load_file(str(tmp_path / "run" / "best_val" / "model.safetensors"))
    assert all(torch.equal(best_weights[k], v) for k, v in _weights(tmp_path / "run").items())
    with pytest.raises(ConfigError, match="val_episodes"):
        train(config, hand_dataset, tmp_path / "r2", steps=2, keep="best_val", progress=False)


def test_an_episode_subset_is_all_it_trains_and_validates_on(tiny, hand_dataset, tmp_path) -> None:
    result = train(tiny(tactile="none", cameras=["wrist"]), hand_dataset, tmp_path / "run", steps=2, batch_size=4, val_episodes=1,
                   episodes=[1, 3, 4], progress=False)  # fmt: skip
    assert sorted(result.train_episodes + result.val_episodes) == [1, 3, 4] and len(result.val_episodes) == 1
    with pytest.raises(ConfigError, match="episodes="):
        train(tiny(tactile="none", cameras=["wrist"]), hand_dataset, tmp_path / "bad", steps=1, episodes=[9], progress=False)

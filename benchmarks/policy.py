"""Benchmark DexVLA at its default size on one CPU core: parameters, training samples/s by data path, chunk latency.

Run from the repo root: `.venv/bin/python -m benchmarks.policy` (writes reports/bench/policy.json).
Two policies: the hand copilot DexGrasp-VLA (wrist camera, instruction, hand state, force + spatial
tactile) and the arm-hand pi_uni-enhance (three cameras, instruction, arm + hand state, enhancement on).
Training runs `pipeline.policies.train` end to end on a video dataset written by the project's writer,
at one batch size, through each data path (decode per sample, frame cache, frozen-vision SFT on cached
tokens), beside the compute-only rate; rows alternate over rounds so a load spike hits them alike.
Each policy trains as the pipeline trains it: at the dropout of the stage that fine-tunes it (params
`hand_vla.dropout`, `pi_uni.dropout`) and with the trainer's optimiser (`pipeline.policies.train`).
`--sft-study STEPS` adds the validation-loss comparison of frozen-vision SFT against full fine-tuning.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")

import torch  # noqa: E402
from lerobot.configs import FeatureType, PolicyFeature  # noqa: E402
from lerobot.policies.factory import make_pre_post_processors  # noqa: E402

from benchmarks.probe import machine_probe_us  # noqa: E402
from pipeline.artifacts import wall_time_s, write_report  # noqa: E402
from pipeline.errors import exit_on_error  # noqa: E402
from pipeline.params import load_params  # noqa: E402
from pipeline.paths import BENCH_POLICY  # noqa: E402
from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy, synthetic  # noqa: E402
from pipeline.policies.dexvla.modeling_dexvla import cpu_has_bf16  # noqa: E402
from pipeline.policies.train import _optimizer as trainer_optimizer  # noqa: E402  (the optimiser train() builds)
from pipeline.policies.train import train  # noqa: E402

IMAGE_HW = (96, 128)
CONTROL_HZ = 30
POLICIES: dict[str, dict[str, Any]] = {
    "hand_dexgrasp_vla": dict(
        arm=False,
        cameras=("wrist",),
        config=dict(cameras=["wrist"], tactile="force_spatial", feature_enhancement=False),
        trained_by="hand_vla",  # the stage whose params (dropout) it trains with
    ),
    "arm_hand_pi_uni_enhance": dict(
        arm=True,
        cameras=("scene_left", "scene_right", "wrist"),
        config=dict(cameras=["scene_left", "scene_right", "wrist"], tactile="none", feature_enhancement=True),
        trained_by="pi_uni",
    ),
}


def as_trained(spec: dict[str, Any], params: Any) -> dict[str, Any]:
    """`spec` at the dropout of the stage that fine-tunes the policy (the pipeline trains nothing at DexVLA's default)."""
    return {**spec, "config": {**spec["config"], "dropout": getattr(params, spec["trained_by"]).dropout}}


def _policy(spec: dict[str, Any]) -> DexVLAPolicy:
    feats = synthetic.features(spec["arm"], spec["cameras"], IMAGE_HW, tactile=True, tactile_raw=False)
    inputs = {
        k: PolicyFeature(FeatureType.VISUAL, (3, *IMAGE_HW))
        if v["dtype"] == "image"
        else PolicyFeature(FeatureType.STATE, tuple(v["shape"]))
        for k, v in feats.items()
        if k.startswith("observation.")
    }
    action = feats["action"]
    config = DexVLAConfig(
        device="cpu",
        input_features=inputs,
        output_features={"action": PolicyFeature(FeatureType.ACTION, tuple(action["shape"]))},
        action_feature_names=list(action["names"]),
        **spec["config"],
    )
    return DexVLAPolicy(config)


def _batch(config: DexVLAConfig, batch_size: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    batch = {
        k: torch.rand(batch_size, *ft.shape, generator=g)
        if ft.type is FeatureType.VISUAL
        else torch.randn(batch_size, *ft.shape, generator=g)
        for k, ft in config.input_features.items()
    }
    batch["observation.language.tokens"] = torch.randint(
        3, config.language_vocab_size, (batch_size, config.tokenizer_max_length), generator=g
    )
    batch["observation.language.attention_mask"] = (
        torch.arange(config.tokenizer_max_length).expand(batch_size, -1) < 9
    )
    batch["action"] = torch.randn(batch_size, config.chunk_size, config.action_dim, generator=g)
    return batch


def _percentiles(samples_ms: list[float]) -> dict[str, float]:
    ordered = sorted(samples_ms)
    return {
        "median": round(statistics.median(ordered), 3),
        "p99": round(ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))], 3),
        "min": round(ordered[0], 3),
        "n": len(ordered),
    }


def bench_inference(policy: DexVLAPolicy, n: int) -> dict[str, dict[str, float]]:
    """One predict_action_chunk at batch 1, the optimised path and the reference path alternating (same noise)."""
    batch = _batch(policy.config, 1)
    del batch["action"]
    noise = torch.randn(1, policy.config.chunk_size, policy.config.action_dim, generator=torch.Generator().manual_seed(1))
    policy.eval()
    diff = float((policy.predict_action_chunk(batch, noise=noise) - policy.predict_action_chunk(batch, noise=noise, reference=True)).abs().max())
    for _ in range(10):
        policy.predict_action_chunk(batch)
        policy.predict_action_chunk(batch, reference=True)
    times: dict[bool, list[float]] = {False: [], True: []}
    for i in range(2 * n):
        reference = bool(i % 2)
        t0 = time.perf_counter()
        policy.predict_action_chunk(batch, reference=reference)
        times[reference].append((time.perf_counter() - t0) * 1e3)
    return {"optimised": _percentiles(times[False]), "reference": _percentiles(times[True]), "max_abs_diff": diff}


def bench_rollout_chunk(policy: DexVLAPolicy, n: int) -> dict[str, float]:
    """One replanning tick as a rollout pays it: raw unbatched frame -> preprocessor -> chunk -> postprocessor."""
    cfg = policy.config
    stats = {
        k: {"mean": torch.zeros(ft.shape[-1]), "std": torch.ones(ft.shape[-1])}
        for k, ft in {**cfg.input_features, **cfg.output_features}.items()
        if ft.type is not FeatureType.VISUAL
    }
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats)
    frame = {k: v[0] for k, v in _batch(cfg, 1).items() if k in cfg.input_features}
    frame["task"] = "pick up the yellow banana and place it in the bin"
    policy.eval()
    for _ in range(5):
        post(policy.predict_action_chunk(pre(frame)))
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        post(policy.predict_action_chunk(pre(frame)))
        times.append((time.perf_counter() - t0) * 1e3)
    return _percentiles(times)


def bench_train_step(policy: DexVLAPolicy, batch_size: int, n: int) -> dict[str, float]:
    batch = _batch(policy.config, batch_size)
    optimizer = trainer_optimizer(policy.config.get_optimizer_preset(), policy.get_optim_params(), "cpu")
    policy.train()
    times = []
    for i in range(n + 2):
        t0 = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        if i >= 2:
            times.append(time.perf_counter() - t0)
    step_s = statistics.median(times)
    return {
        "batch_size": batch_size,
        "step_ms_median": round(step_s * 1e3, 1),
        "samples_per_s": round(batch_size / step_s, 1),
    }


Run = tuple[float, float, float]  # one end-to-end run: samples/s (wall clock), compute samples/s, cache build s


def round_ratios(runs: dict[str, list[Run]]) -> dict[str, float]:
    """The data-path ratios, each the median over rounds of the ratio inside one round (the rows of a round
    run back to back, so they share the machine's spell; `decode` has one round, paired with the first)."""

    def ratio(row: str, field: int, over: str = "frame_cache", over_field: int = 1) -> float:
        return statistics.median(a[field] / b[over_field] for a, b in zip(runs[row], runs[over], strict=False))

    return {
        "frame_cache_over_compute": round(ratio("frame_cache", 0), 3),
        "decode_over_compute": round(ratio("decode", 0), 3),
        "frame_cache_over_decode": round(ratio("frame_cache", 0, "decode", 0), 1),
        "sft_compute_over_full_compute": round(ratio("sft_frozen_vision", 1), 2),
        "sft_wall_over_full_compute": round(ratio("sft_frozen_vision", 0), 2),
        "sft_bf16_compute_over_full_compute": round(ratio("sft_frozen_vision_bf16", 1), 2),
    }


def bench_data_paths(
    name: str, spec: dict[str, Any], batch_size: int, steps: int, rounds: int, workdir: Path
) -> dict[str, Any]:
    """`pipeline.policies.train` on a video dataset at 96x128 through each data path, at one batch size.

    decode: LeRobot decodes every camera of every sample (today's path for a new user); frame_cache:
    frames decoded once per dataset version, memory-mapped; sft_frozen_vision: camera encoders frozen,
    their tokens cached per frame (the SFT path); _bf16: the same under bfloat16 autocast where the CPU has
    bf16 units (train_autocast="auto", float32 elsewhere). compute: forward, backward and optimiser step of the
    frame-cache runs, data excluded: the compute-only rate of full fine-tuning.
    """
    root = workdir / f"video_{name}"
    t0 = time.perf_counter()
    synthetic.build_video(root, repo_id=f"bench/{name}", n_episodes=4, episode_length=48, arm=spec["arm"],
                          cameras=spec["cameras"], image_hw=IMAGE_HW)  # fmt: skip
    write_s = time.perf_counter() - t0
    cache = workdir / "cache"
    paths = {
        "decode": (dict(), False, 2),
        "frame_cache": (dict(), cache, steps),
        "sft_frozen_vision": (dict(freeze_vision=True), cache, steps),
        "sft_frozen_vision_bf16": (dict(freeze_vision=True, train_autocast="auto"), cache, steps),
    }
    runs: dict[str, list[Run]] = {k: [] for k in paths}
    for r in range(rounds):
        for row, (extra, frame_cache, n_steps) in paths.items():
            if row == "decode" and r:  # seconds per sample: one round says it
                continue
            result = train(DexVLAConfig(device="cpu", **spec["config"], **extra), root, workdir / f"run_{name}_{row}_{r}",
                           steps=n_steps, batch_size=batch_size, progress=False, frame_cache=frame_cache)  # fmt: skip
            summary = json.loads((result.out_dir / "train_summary.json").read_text())
            runs[row].append((result.samples_per_s, result.compute_samples_per_s, summary["cache_seconds"]))
    rows = {
        row: {
            "samples_per_s": round(statistics.median(x[0] for x in got), 1),
            "compute_samples_per_s": round(statistics.median(x[1] for x in got), 1),
            "steps": paths[row][2],
            "cache_build_s": round(got[0][2], 2),
            "samples_per_s_by_round": [round(x[0], 1) for x in got],
            "compute_samples_per_s_by_round": [round(x[1], 1) for x in got],
        }
        for row, got in runs.items()
    }
    compute = rows["frame_cache"]["compute_samples_per_s"]
    rows["compute"] = {"samples_per_s": compute, "what": "compute_samples_per_s of the frame_cache runs"}
    return {
        "dataset": f"synthetic video (av1, pipeline.data.lerobot_writer), 4 episodes x 48 frames, {len(spec['cameras'])} camera(s)",
        "dataset_write_s": round(write_s, 1),
        "batch_size": batch_size,
        "rounds": rounds,
        "rows": rows,
        "ratios": round_ratios(runs),
    }


def sft_study(steps: int, batch_size: int, workdir: Path, spec: dict[str, Any]) -> dict[str, Any]:
    """Validation loss of frozen-vision SFT (1 and 4 cached views, fp32 and bf16) against full fine-tuning, hand policy.

    A base model is trained on one synthetic video dataset; each variant fine-tunes it for `steps` on
    another (other seed: new targets and hand closures), validated on 2 held-out episodes.
    """
    data = {}
    for role, seed in (("base", 10), ("task", 11)):
        data[role] = workdir / f"study_{role}"
        synthetic.build_video(data[role], repo_id=f"study/{role}", n_episodes=10, episode_length=48, arm=False,
                              cameras=spec["cameras"], image_hw=IMAGE_HW, seed=seed)  # fmt: skip
    cache = workdir / "cache"
    base = train(DexVLAConfig(device="cpu", **spec["config"]), data["base"], workdir / "study_base_run", steps=steps,
                 batch_size=batch_size, progress=False, frame_cache=cache)  # fmt: skip
    variants = {"full_finetune": {}, "frozen_vision_views1": dict(freeze_vision=True, vision_token_views=1),
                "frozen_vision_views4": dict(freeze_vision=True, vision_token_views=4),
                "frozen_vision_views4_bf16": dict(freeze_vision=True, vision_token_views=4, train_autocast="auto")}  # fmt: skip
    out: dict[str, Any] = {"steps": steps, "batch_size": batch_size, "val_episodes": 2, "dataset": "synthetic video, 10 episodes x 48 frames"}
    for variant, extra in variants.items():
        result = train(DexVLAConfig(device="cpu", **spec["config"], **extra), data["task"], workdir / f"study_{variant}",
                       steps=steps, batch_size=batch_size, val_episodes=2, init_from=base.pretrained_dir,
                       progress=False, frame_cache=cache, log_every=max(1, steps // 4))  # fmt: skip
        out[variant] = {"val_loss": round(float(result.val_loss), 4), "train_loss": round(result.train_loss, 4),
                        "samples_per_s": round(result.samples_per_s, 1)}  # fmt: skip
    return out


HEADLINE = tuple(f"policies.{name}.chunk_inference_ms.optimised.median" for name in POLICIES)  # training rates: in the report


def main(argv: list[str] | None = None) -> dict[str, Any]:
    params = load_params()
    bench = params.bench  # the defaults of the sizes below (the smoke profile makes them small)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(BENCH_POLICY.report), help="the full report; its headline figures go beside it as <name>.metrics.json")
    parser.add_argument("--inference-iters", type=int, default=bench.policy_iters)
    parser.add_argument("--train-iters", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--e2e-steps", type=int, default=bench.policy_e2e_steps, help="steps of each end-to-end run (0 skips them)")
    parser.add_argument("--rounds", type=int, default=bench.policy_rounds,
                        help="rounds of the alternating end-to-end runs (the median is reported: a warm round)")
    parser.add_argument("--sft-study", type=int, default=0, metavar="STEPS", help="also compare frozen-vision SFT with full fine-tuning (steps per run; 0 skips)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    started = time.time()
    load_before = os.getloadavg()
    probe_before = machine_probe_us()
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in POLICIES.items():
            spec = as_trained(spec, params)
            policy = _policy(spec)
            cfg = policy.config
            entry: dict[str, Any] = {
                "config": {
                    **spec["config"],
                    "image_hw": list(IMAGE_HW),
                    "chunk_size_H": cfg.chunk_size,
                    "n_action_steps": cfg.n_action_steps,
                    "euler_steps_K": cfg.num_inference_steps,
                    "dim_model": cfg.dim_model,
                    "dim_expert": cfg.dim_expert,
                    "action_dim": cfg.action_dim,
                    "prefix_tokens": int(policy.model.embed_prefix(_batch(cfg, 1), trim_language=False)[0].shape[1]),
                },
                "parameters": sum(p.numel() for p in policy.parameters()),
                "chunk_inference_ms": bench_inference(policy, args.inference_iters),
                "chunk_with_processors_ms": bench_rollout_chunk(policy, args.inference_iters // 4),
                "train_step": bench_train_step(policy, args.batch_size, args.train_iters),
            }
            entry["chunk_under_30ms"] = entry["chunk_inference_ms"]["optimised"]["median"] < 1e3 / CONTROL_HZ
            if args.e2e_steps:
                entry["train_end_to_end"] = bench_data_paths(
                    name, spec, args.batch_size, args.e2e_steps, args.rounds, Path(tmp)
                )
            results[name] = entry
        study = sft_study(args.sft_study, args.batch_size, Path(tmp), as_trained(POLICIES["hand_dexgrasp_vla"], params)) if args.sft_study else None
    report = {
        "policies": results,
        **({"sft_study": study} if study else {}),
        "meta": {
            "what": (
                "DexVLA default size, one core (torch.set_num_threads(1)), each policy at the dropout of the "
                "stage that fine-tunes it (config.dropout) and with the trainer's fused AdamW. chunk_inference_ms: one "
                "predict_action_chunk (K Euler steps) at batch 1 on a preprocessed observation, optimised "
                "and reference path alternating; chunk_with_processors_ms: raw frame through "
                "pre/postprocessors too. train_step: forward, backward and AdamW step on in-memory batches "
                "(full fine-tuning); train_end_to_end: pipeline.policies.train on a video dataset written by "
                "the project's writer, data loading included, per data path (samples_per_s wall clock, "
                "compute_samples_per_s without data), at one batch size."
            ),
            "machine": {
                "platform": platform.platform(),
                "processor": _cpu_name(),
                "cpu_count": os.cpu_count(),
            },
            "loadavg_before": [round(x, 2) for x in load_before],
            "loadavg_after": [round(x, 2) for x in os.getloadavg()],
            "machine_probe_us": {"before": probe_before, "after": machine_probe_us()},
            "cpu_bf16_units": cpu_has_bf16(),
            "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "torch": torch.__version__,
            "python": platform.python_version(),
            "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "command": " ".join(
                [
                    Path(sys.executable).name,
                    "-m",
                    "benchmarks.policy",
                    *(argv if argv is not None else sys.argv[1:]),
                ]
            ),
            "seconds": round(time.time() - started, 1),
        },
    }
    report["wall_time_s"] = wall_time_s()
    if study:
        print("sft study:", json.dumps(study))
    keys = HEADLINE if args.e2e_steps else tuple(k for k in HEADLINE if ".train_end_to_end." not in k)
    write_report(report, args.out, args.out.with_suffix(".metrics.json"), keys)
    for name, entry in results.items():
        inf = entry["chunk_inference_ms"]
        line = (
            f"{name}: {entry['parameters']:,} params, chunk {inf['optimised']['median']:.1f} ms median "
            f"(reference {inf['reference']['median']:.1f}), train step {entry['train_step']['samples_per_s']} samples/s"
        )
        if "train_end_to_end" in entry:
            rows = entry["train_end_to_end"]["rows"]
            line += "; end to end " + ", ".join(f"{k} {v['samples_per_s']}" for k, v in rows.items()) + " samples/s"
            line += f"; sft compute {rows['sft_frozen_vision']['compute_samples_per_s']}"
        print(line)
    print(f"wrote {args.out}")
    return report


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    exit_on_error(main)

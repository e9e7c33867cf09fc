"""Benchmark DexVLA at its default size on one CPU core: parameters, training samples/s, chunk inference latency.

Run from the repo root: `.venv/bin/python -m benchmarks.policy` (writes reports/bench/policy.json).
Two policies: the hand copilot DexGrasp-VLA (wrist camera, instruction, hand state, force + spatial
tactile) and the arm-hand pi_uni-enhance (three cameras, instruction, arm + hand state, enhancement on).
"""

from __future__ import annotations

import argparse
import datetime as dt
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

from pipeline.artifacts import wall_time_s, write_report  # noqa: E402
from pipeline.errors import exit_on_error  # noqa: E402
from pipeline.paths import BENCH_POLICY  # noqa: E402
from pipeline.policies.dexvla import DexVLAConfig, DexVLAPolicy, synthetic  # noqa: E402
from pipeline.policies.train import train  # noqa: E402

IMAGE_HW = (96, 128)
CONTROL_HZ = 30
POLICIES: dict[str, dict[str, Any]] = {
    "hand_dexgrasp_vla": dict(
        arm=False,
        cameras=("wrist",),
        config=dict(cameras=["wrist"], tactile="force_spatial", feature_enhancement=False),
    ),
    "arm_hand_pi_uni_enhance": dict(
        arm=True,
        cameras=("scene_left", "scene_right", "wrist"),
        config=dict(cameras=["scene_left", "scene_right", "wrist"], tactile="none", feature_enhancement=True),
    ),
}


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


def bench_inference(policy: DexVLAPolicy, n: int) -> dict[str, float]:
    batch = _batch(policy.config, 1)
    del batch["action"]
    policy.eval()
    for _ in range(10):
        policy.predict_action_chunk(batch)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        policy.predict_action_chunk(batch)
        times.append((time.perf_counter() - t0) * 1e3)
    return _percentiles(times)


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
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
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


def bench_end_to_end(
    name: str, spec: dict[str, Any], batch_size: int, steps: int, workdir: Path
) -> dict[str, Any]:
    """`pipeline.policies.train` on a synthetic LeRobot dataset at 96x128: data loading, preprocessing included."""
    root = workdir / f"ds_{name}"
    ds = synthetic.build(
        root,
        repo_id=f"bench/{name}",
        n_episodes=4,
        episode_length=48,
        arm=spec["arm"],
        cameras=spec["cameras"],
        image_hw=IMAGE_HW,
    )
    result = train(
        DexVLAConfig(device="cpu", **spec["config"]),
        ds,
        workdir / f"run_{name}",
        steps=steps,
        batch_size=batch_size,
        progress=False,
    )
    return {
        "dataset": "synthetic, images stored in parquet (no video), tactile raw included",
        "batch_size": batch_size,
        "steps": steps,
        "samples_per_s": round(result.samples_per_s, 1),
        "compute_samples_per_s": round(result.compute_samples_per_s, 1),
    }


HEADLINE = tuple(f"policies.{name}.{key}" for name in POLICIES for key in ("chunk_inference_ms.median", "train_step.samples_per_s"))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(BENCH_POLICY.report), help="the full report; its headline figures go beside it as <name>.metrics.json")
    parser.add_argument("--inference-iters", type=int, default=200)
    parser.add_argument("--train-iters", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--e2e-steps", type=int, default=8, help="steps of the end-to-end run (0 skips it)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    started = time.time()
    load_before = os.getloadavg()
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in POLICIES.items():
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
                    "prefix_tokens": int(policy.model.embed_prefix(_batch(cfg, 1))[0].shape[1]),
                },
                "parameters": sum(p.numel() for p in policy.parameters()),
                "chunk_inference_ms": bench_inference(policy, args.inference_iters),
                "chunk_with_processors_ms": bench_rollout_chunk(policy, args.inference_iters // 4),
                "train_step": bench_train_step(policy, args.batch_size, args.train_iters),
            }
            entry["chunk_under_30ms"] = entry["chunk_inference_ms"]["median"] < 1e3 / CONTROL_HZ
            if args.e2e_steps:
                entry["train_end_to_end"] = bench_end_to_end(
                    name, spec, args.batch_size, args.e2e_steps, Path(tmp)
                )
            results[name] = entry
    report = {
        "policies": results,
        "meta": {
            "what": (
                "DexVLA default size, one core (torch.set_num_threads(1)). chunk_inference_ms: one "
                "predict_action_chunk (K Euler steps) at batch 1 on a preprocessed observation; "
                "chunk_with_processors_ms: raw frame through pre/postprocessors too. train_step: forward, "
                "backward and AdamW step on in-memory batches; train_end_to_end: pipeline.policies.train "
                "on a synthetic LeRobot dataset, data loading included."
            ),
            "machine": {
                "platform": platform.platform(),
                "processor": _cpu_name(),
                "cpu_count": os.cpu_count(),
            },
            "loadavg_before": [round(x, 2) for x in load_before],
            "loadavg_after": [round(x, 2) for x in os.getloadavg()],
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
    write_report(report, args.out, args.out.with_suffix(".metrics.json"), HEADLINE)
    for name, entry in results.items():
        inf = entry["chunk_inference_ms"]
        print(
            f"{name}: {entry['parameters']:,} params, chunk {inf['median']:.1f} ms median / {inf['p99']:.1f} ms p99, "
            f"train {entry['train_step']['samples_per_s']} samples/s (model)"
            + (
                f", {entry['train_end_to_end']['samples_per_s']} samples/s (end to end)"
                if "train_end_to_end" in entry
                else ""
            )
        )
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

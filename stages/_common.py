"""Shared plumbing of the stage entry points: params path, logging, output folders."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from pipeline.config import Params, load_params
from pipeline.errors import DexcopilotError


def parse(description: str) -> tuple[argparse.Namespace, Params]:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        return args, load_params(args.params)
    except DexcopilotError as e:
        sys.exit(f"error: {e}")


def workers(requested: int) -> int:
    return requested if requested > 0 else max(1, len(os.sched_getaffinity(0)))


def out(path: str) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def write_curve(path: str, rows: list[dict]) -> None:
    """A training curve as CSV for `dvc plots` (columns from the first row)."""
    import csv

    p = out(path)
    keys = list(rows[0]) if rows else ["step"]
    with p.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def load_lerobot(root: str, repo_id: str):
    """A LeRobot dataset of a previous stage, offline, decoded with PyAV."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def episode_rows(root: str) -> list[dict]:
    """The per-episode metadata rows (source, success, params...) of a dexcopilot dataset."""
    import json

    from pipeline.data.lerobot_writer import EPISODES_META

    return [json.loads(line) for line in (Path(root) / EPISODES_META).read_text().splitlines() if line.strip()]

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

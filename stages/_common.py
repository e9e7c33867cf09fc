"""Shared plumbing of the stage entry points: the params file, logging, the parallel backend."""

from __future__ import annotations

import argparse
import logging
import sys

from pipeline import parallel
from pipeline.config import Params
from pipeline.errors import DexcopilotError
from pipeline.params import load_params


def parse(description: str) -> tuple[argparse.Namespace, Params]:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        params = load_params(args.params)
    except DexcopilotError as e:
        sys.exit(f"error: {e}")
    parallel.configure(params.parallel)
    return args, params

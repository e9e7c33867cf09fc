"""Shared plumbing of the stage entry points: the params file, logging, the parallel backend."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from typing import Any

from pipeline import parallel
from pipeline.config import Params
from pipeline.errors import DexcopilotError
from pipeline.params import load_params


def parse(description: str, add_arguments: Callable[[argparse.ArgumentParser], Any] | None = None) -> tuple[argparse.Namespace, Params]:
    """The stage's arguments (`--params`, and whatever `add_arguments` adds, e.g. a foreach item) and its params."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    if add_arguments is not None:
        add_arguments(parser)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        params = load_params(args.params)
    except DexcopilotError as e:
        sys.exit(f"error: {e}")
    parallel.configure(params.parallel)
    return args, params

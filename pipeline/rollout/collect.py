"""Resumable, parallel episode collection into an EpisodeStore (one writer, many worker processes)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from typing import Any

from tqdm import tqdm

from pipeline.data.episodes import EpisodeMeta, EpisodeStore, json_default


def fingerprint(spec: Any, salt: str = "") -> str:
    """A short stable hash of an episode's spec (and `salt`, e.g. the code that runs it): a staged
    episode is reused only if it matches."""
    text = json.dumps(spec, default=json_default, sort_keys=True) if not hasattr(spec, "__dataclass_fields__") else repr(spec)
    return hashlib.sha256((salt + text).encode()).hexdigest()[:16]


def code_digest(*packages: str) -> str:
    """Hash of the Python sources under `packages` (paths): staged episodes recorded by other code
    are not reused, so the same params and code always give the same dataset."""
    h = hashlib.sha256()
    for package in packages:
        for path in sorted(Path(package).rglob("*.py")):
            h.update(str(path).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def collect(
    store: EpisodeStore,
    specs: Sequence[Any],
    worker: Callable[[Any], tuple[EpisodeMeta, dict]],
    workers: int,
    desc: str,
    salt: str = "",
) -> dict[str, int]:
    """Run `worker(spec)` for every spec not already staged with the same fingerprint; stage each
    result as soon as it finishes, so an interrupted run keeps its finished episodes and resumes.

    Each spec needs an `index`; the worker returns (meta, frames) and must be a module-level
    function (it runs in spawned processes). Staged episodes outside the plan are removed.
    """
    store.clean_partial()
    wanted = {s.index: fingerprint(s, salt) for s in specs}
    reused = 0
    for index in store.done_indices():
        if wanted.get(index) == store.meta(index).params.get("spec_fingerprint"):
            reused += 1
        else:
            store.remove(index)
    todo = [s for s in specs if s.index not in store]
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc=desc, unit="episode")
    if todo:
        with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=get_context("spawn")) as pool:
            pending = {pool.submit(worker, s): s for s in todo}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = pending.pop(fut)
                    meta, frames = fut.result()
                    params = dict(meta.params) | {"spec_fingerprint": wanted[spec.index]}
                    store.put(EpisodeMeta(**(meta.to_json() | {"params": params})), frames)
                    bar.update(1)
    bar.close()
    return {"planned": len(specs), "reused": reused, "collected": len(todo)}

"""Resumable, parallel work: episode collection into an EpisodeStore, and trials whose results are kept as they finish."""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pipeline.artifacts import json_default
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.schema import FrameValueError
from pipeline.parallel import imap

logger = logging.getLogger(__name__)


def fingerprint(spec: Any, salt: str = "") -> str:
    """A short stable hash of an episode's spec (and `salt`, e.g. the code that runs it): a staged
    episode is reused only if it matches."""
    try:
        text = repr(spec) if hasattr(spec, "__dataclass_fields__") else json.dumps(spec, default=json_default, sort_keys=True)
    except TypeError:  # a tuple of configs and specs: their reprs are deterministic
        text = repr(spec)
    return hashlib.sha256((salt + text).encode()).hexdigest()[:16]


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

    Each spec needs an `index`; the worker returns (meta, frames) and must be picklable (a
    module-level function or a partial of one: it runs in spawned processes). Staged episodes
    outside the plan are removed, and so is a staged episode whose arrays file is damaged (it is
    collected again). An episode whose physics went unstable (`meta.invalid_reason`) or whose frames
    hold NaN or impossible values is rejected, not staged: it stays out of the dataset, is counted,
    and a rerun tries it again. `salt`: `pipeline.codegraph.code_digest` of the code the worker runs.
    """
    store.clean_partial()
    wanted = {s.index: fingerprint(s, salt) for s in specs}
    reused = repaired = 0
    for index in store.done_indices():
        if wanted.get(index) != store.meta(index).params.get("spec_fingerprint"):
            store.remove(index)
        elif why := store.verify(index):
            logger.warning("collecting episode %d again: %s", index, why)
            store.remove(index)
            repaired += 1
        else:
            reused += 1
    for index in store.rejected():
        if index not in wanted:
            store.unreject(index)
    todo = [s for s in specs if s.index not in store]
    for i, (meta, frames) in imap(worker, todo, workers, desc=desc, unit="episode", total=len(specs), initial=len(specs) - len(todo)):
        meta = EpisodeMeta(**(meta.to_json() | {"params": dict(meta.params) | {"spec_fingerprint": wanted[todo[i].index]}}))
        if reason := meta.invalid_reason:
            store.reject(meta, "sim_unstable", reason)
            continue
        try:
            store.put(meta, frames)
        except FrameValueError as e:
            store.reject(meta, "invalid_frame", str(e))
    rejected = len(store.rejected())
    return {"planned": len(specs), "reused": reused, "collected": len(todo), "rejected": rejected, "repaired": repaired}


def file_digest(*paths: str | Path) -> str:
    """A short hash of the bytes of `paths` that exist (a checkpoint a trial loads), for a salt."""
    h = hashlib.sha256()
    for p in map(Path, paths):
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def resumable_map(
    fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int, staging: str | Path, desc: str, salt: str = "", unit: str = "trial",
) -> list[Any]:  # fmt: skip
    """[fn(job) for job in jobs] in parallel, each JSON-able result kept in `staging` as it finishes,
    so a stage interrupted (Ctrl-C, a crash) resumes where it was: a rerun runs only the jobs without
    a kept result for the same job and `salt` (the code, the checkpoints). Results outside the plan go."""
    root = Path(staging)
    root.mkdir(parents=True, exist_ok=True)
    keys = [fingerprint(job, salt) for job in jobs]
    for p in root.glob("*.json"):
        if p.stem not in set(keys):
            p.unlink()
    results: dict[int, Any] = {}
    for i, key in enumerate(keys):
        path = root / f"{key}.json"
        if path.is_file():
            try:
                results[i] = json.loads(path.read_text())
            except json.JSONDecodeError:
                path.unlink()  # a crash mid-write: run it again
    todo = [i for i in range(len(jobs)) if i not in results]
    for k, result in imap(fn, [jobs[i] for i in todo], workers, desc=desc, unit=unit, total=len(jobs), initial=len(results)):
        i = todo[k]
        tmp = root / f".{keys[i]}.json.tmp"
        tmp.write_text(json.dumps(result, default=json_default))
        os.replace(tmp, root / f"{keys[i]}.json")
        results[i] = result
    return [results[i] for i in range(len(jobs))]

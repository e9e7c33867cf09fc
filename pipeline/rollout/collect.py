"""Resumable, parallel episode collection into an EpisodeStore (one writer, many worker processes)."""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable, Sequence
from typing import Any

from pipeline.artifacts import json_default
from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.data.schema import FrameValueError
from pipeline.parallel import imap

logger = logging.getLogger(__name__)


def fingerprint(spec: Any, salt: str = "") -> str:
    """A short stable hash of an episode's spec (and `salt`, e.g. the code that runs it): a staged
    episode is reused only if it matches."""
    text = json.dumps(spec, default=json_default, sort_keys=True) if not hasattr(spec, "__dataclass_fields__") else repr(spec)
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

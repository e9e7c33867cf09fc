"""Collections that keep a number of successes per object: seeded attempts, run in rounds, staged as they finish.

Each target object has a seeded sequence of attempts (attempt k is drawn from the seed, the object and
k alone), independent of the cap and of the other objects. A round runs each object's next attempts,
as many as it still lacks successes, within its cap; the outcomes decide the next round, so the plan
is deterministic from the project seed. Every attempt is staged, failures too: a resumed run reuses
them all and a report sees every outcome. `hand_vla_demos` (grasps) and `sa_demos` (pick-and-place
sessions) are both such collections.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from pipeline.data.episodes import EpisodeMeta, EpisodeStore
from pipeline.rollout.collect import collect, fingerprint


class Attempt(Protocol):
    index: int  # staged index: attempt * n_targets + the target's position in the plan
    target: str
    attempt: int  # 0, 1, ... for this target


class AttemptPlan:
    """The seeded attempts of every target, and which of them each round runs. `attempt(position, k)`
    builds attempt k of target `position`; it must depend on nothing but its arguments and the seed."""

    def __init__(self, targets: Sequence[str], successes_per_object: int, max_attempts: int, attempt: Callable[[int, int], Attempt]) -> None:
        self.targets, self.want, self.cap, self.attempt = list(targets), successes_per_object, max_attempts, attempt

    def index(self, position: int, k: int) -> int:
        return k * len(self.targets) + position

    def every_attempt(self) -> list[Attempt]:
        """Every attempt the cap allows, in index order."""
        return [self.attempt(p, k) for k in range(self.cap) for p in range(len(self.targets))]

    def next_round(self, outcomes: Mapping[str, Sequence[bool]]) -> list[Attempt]:
        """The attempts to run next, given each target's outcomes so far (in attempt order): as many
        as it still lacks successes, within the cap; [] when every target is done."""
        batch = []
        for p, target in enumerate(self.targets):
            done = list(outcomes.get(target, ()))
            need = min(self.want - sum(done), self.cap - len(done))
            batch += [self.attempt(p, k) for k in range(len(done), len(done) + max(need, 0))]
        return sorted(batch, key=lambda s: s.index)


@dataclass
class RoundsResult:
    rows: list[dict[str, Any]]  # one per attempt run, in index order (`row_of`'s, with `rejected`)
    rejected: list[dict]  # the rejected attempts' records
    counts: dict[str, int]  # attempts, collected, reused, rejected, repaired, rounds


def collect_in_rounds(
    plan: AttemptPlan, store: EpisodeStore, worker: Callable[[Any], tuple[EpisodeMeta, dict]], workers: int, desc: str, salt: str,
    row_of: Callable[[Any, Mapping[str, Any]], dict[str, Any]],
) -> RoundsResult:  # fmt: skip
    """Rounds of `plan` into `store` until every target has its successes or its cap, resuming what is
    staged. `row_of(spec, meta)`: the report's row of one attempt from its staged (or rejected)
    metadata; it must carry `success` and `rejected` ("" or why the attempt stayed out of the store)."""
    possible = {s.index: s for s in plan.every_attempt()}
    outcomes: dict[str, list[bool]] = {}
    rows: list[dict[str, Any]] = []
    rejected: dict[int, dict] = {}
    counts = {"collected": 0, "repaired": 0, "rounds": 0}
    while batch := plan.next_round(outcomes):
        counts["rounds"] += 1
        # name every staged attempt a later round may reuse, or collect() would unstage it
        ahead = [s for i, s in possible.items() if i in store and store.meta(i).params.get("spec_fingerprint") == fingerprint(s, salt)]
        specs = sorted({s.index: s for s in (*ahead, *batch)}.values(), key=lambda s: s.index)
        done = collect(store, specs, worker, workers, f"{desc}, round {counts['rounds']}", salt)
        counts["collected"] += done["collected"]
        counts["repaired"] += done["repaired"]
        now_rejected = store.rejected()
        for s in batch:
            if s.index in now_rejected:
                rejected[s.index] = now_rejected[s.index]
            rows.append(row_of(s, store.meta(s.index).to_json() if s.index in store else now_rejected[s.index]))
            outcomes.setdefault(s.target, []).append(rows[-1]["success"])
    # the final plan alone: unstages what an earlier run staged beyond it (nothing runs again)
    final = [possible[r["index"]] for r in sorted(rows, key=lambda r: r["index"]) if not r["rejected"]]
    collect(store, final, worker, workers, f"{desc}, staged", salt)
    counts |= {"attempts": len(rows), "reused": max(0, len(rows) - counts["collected"]), "rejected": len(rejected)}
    return RoundsResult(sorted(rows, key=lambda r: r["index"]), list(rejected.values()), counts)


class PublishedAttempts(EpisodeStore):
    """The staged attempts a dataset holds: the successful ones (`successful_only`), or all of them."""

    def __init__(self, store: EpisodeStore, successful_only: bool) -> None:
        super().__init__(store.root, store.schema)
        self.successful_only = successful_only

    def done_indices(self) -> list[int]:
        done = super().done_indices()
        return [i for i in done if self.meta(i).success] if self.successful_only else done

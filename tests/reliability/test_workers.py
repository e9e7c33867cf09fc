"""Item 5: a parallel stage killed with SIGKILL leaves no process behind (workers, resource tracker)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
import yaml
from faults import popen


def descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = {int(k) for k in (task / "children").read_text().split()}
            except OSError:
                continue
            todo += list(kids - out)
            out |= kids
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("backend", ["local", "dask"])
def test_kill_9_of_a_parallel_stage_leaves_no_child(project, backend):
    raw = yaml.safe_load((project / "params.yaml").read_text())
    raw["parallel"]["backend"] = backend  # dask: a LocalCluster (nannies and their workers)
    raw["grasp_check"]["hold_s"] = 1000.0  # long tasks: the workers are busy when the stage dies
    (project / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    proc = popen(["-m", "stages.grasp_check", "--params", "params.yaml"], project)  # workers: 0 = one per core
    kids, survivors = kill_9_once_started(proc, settle_s=2.0)  # the workers are busy with grasps by then
    assert survivors == [], f"{len(survivors)} of {len(kids)} children outlived the stage by 5 s"


def kill_9_once_started(proc, settle_s: float) -> tuple[set[int], list[int]]:
    """Wait for the stage's two workers (and the resource tracker), `settle_s` more, then `kill -9` the
    stage: (its children then, those still alive 5 s later). Survivors are killed, not left behind."""
    deadline = time.monotonic() + 120
    kids: set[int] = set()
    while time.monotonic() < deadline and len(kids) < 3:  # two workers and the resource tracker
        time.sleep(0.2)
        kids = descendants(proc.pid)
    assert len(kids) >= 2, "the stage never started its workers"
    time.sleep(settle_s)
    kids = descendants(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(alive(k) for k in kids):
        time.sleep(0.1)
    survivors = [k for k in kids if alive(k)]
    for k in survivors:  # do not leave them behind if the test fails
        os.kill(k, signal.SIGKILL)
    return kids, survivors


SLOW_START = """
import time

import pipeline  # noqa: F401  (a worker's first import of the package)
from pipeline.parallel import map_ordered

if __name__ == "__mp_main__":  # a spawned worker re-importing the stage's module: a slow start (heavy imports, a loaded machine)
    time.sleep(60)


def task(x):
    time.sleep(600)


if __name__ == "__main__":
    map_ordered(task, [1, 2], workers=2, desc="slow start", progress=False)
"""


def test_kill_9_while_the_workers_are_still_starting_leaves_no_child(project):
    """Killed before pipeline.parallel's initializer has run in its workers (they are still importing the
    stage's modules), a stage still takes them along: they ask for SIGKILL at their first import of pipeline."""
    (project / "slow_start.py").write_text(SLOW_START)
    proc = popen(["slow_start.py"], project)
    kids, survivors = kill_9_once_started(proc, settle_s=3.0)  # the workers are in their slow start, past their first import of pipeline
    assert survivors == [], f"{len(survivors)} of {len(kids)} starting children outlived the stage by 5 s"

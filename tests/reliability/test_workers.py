"""Item 5: a parallel stage killed with SIGKILL leaves no process behind (workers, resource tracker)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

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


def test_kill_9_of_a_parallel_stage_leaves_no_child(project):
    proc = popen(["-m", "stages.grasp_check", "--params", "params.yaml"], project)  # workers: 0 = one per core
    deadline = time.monotonic() + 120
    kids: set[int] = set()
    while time.monotonic() < deadline and len(kids) < 2:  # the pool's workers (and the resource tracker)
        time.sleep(0.2)
        kids = descendants(proc.pid)
    assert len(kids) >= 2, "the stage never started its workers"
    time.sleep(1.0)  # the workers are busy with grasps
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(alive(k) for k in kids):
        time.sleep(0.1)
    survivors = [k for k in kids if alive(k)]
    for k in survivors:  # do not leave them behind if the test fails
        os.kill(k, signal.SIGKILL)
    assert survivors == [], f"{len(survivors)} of {len(kids)} children outlived the stage by 5 s"

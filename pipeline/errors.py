"""The project's error types: one base, each message says what was wrong and what to do."""

from __future__ import annotations

import atexit
import os
import sys
import threading
from collections.abc import Callable
from typing import Any, NoReturn


class DexcopilotError(Exception):
    """Base of every error this project raises on purpose."""


class ConfigError(DexcopilotError, ValueError):
    """A params file is missing, malformed, or has a missing/unknown key or a wrong type."""


class UnknownNameError(DexcopilotError, KeyError):
    """A name (object, scene, mode, hand, camera...) that the registry does not know."""

    def __init__(self, kind: str, name: object, known: list[str] | tuple[str, ...]) -> None:
        self.kind, self.name, self.known = kind, name, list(known)
        shown = ", ".join(map(str, self.known[:12])) + (" ..." if len(self.known) > 12 else "")
        plural = kind[:-1] + "ies" if kind.endswith("y") else kind + "s"
        super().__init__(f"unknown {kind} {name!r}; known {plural}: {shown}")

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])

    def __reduce__(self) -> tuple:  # raised in a worker process, it is pickled back to the parent
        return (type(self), (self.kind, self.name, self.known))


class DatasetError(DexcopilotError):
    """A dataset failed validation (schema, shapes, NaN, timestamps)."""


def exit_on_error(main: Callable[[], Any]) -> NoReturn:
    """Run an entry point (a stage, a benchmark, a CLI) and end the process: a DexcopilotError (a bad param, a
    missing or damaged input, also one raised in a worker process) ends it with one `error: ...` line on
    stderr and exit status 2, without a traceback; anything else is a bug and keeps its traceback. When
    `main` returns, the process ends through `end_process`, with `main`'s result as the status if it is an
    int (0 otherwise)."""
    try:
        result = main()
    except DexcopilotError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    end_process(result if isinstance(result, int) and not isinstance(result, bool) else 0)


def end_process(status: int = 0) -> NoReturn:
    """End this process with `status`, skipping the interpreter's teardown.

    Once torch and LeRobot are imported, tearing down the module graph takes about 1 s on this machine
    kind, after the work is done, and every stage of a `dvc repro` pays it. What the teardown would do
    that matters still happens: the exit handlers run (the pool's workers stopped, logging flushed,
    temporary folders removed, `weakref.finalize` callbacks) and stdout and stderr are flushed. Outputs
    are written and closed by the code that writes them, never left to a garbage collector.
    While a non-daemon thread is still running, this is an ordinary `sys.exit`, which waits for it.
    """
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(status)
    _flush()
    atexit._run_exitfuncs()
    _flush()
    os._exit(status)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can reach it
            pass

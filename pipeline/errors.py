"""The project's error types: one base, each message says what was wrong and what to do."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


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


def exit_on_error(main: Callable[[], T]) -> T:
    """Run an entry point (a stage, a benchmark, a CLI): a DexcopilotError (a bad param, a missing or
    damaged input, also one raised in a worker process) ends it with one `error: ...` line on stderr
    and exit status 2, without a traceback; anything else is a bug and keeps its traceback."""
    try:
        return main()
    except DexcopilotError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)

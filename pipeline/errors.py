"""The project's error types: one base, each message says what was wrong and what to do."""

from __future__ import annotations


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


class DatasetError(DexcopilotError):
    """A dataset failed validation (schema, shapes, NaN, timestamps)."""

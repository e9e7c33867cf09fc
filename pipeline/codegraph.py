"""The project's import graph, read from the source with `ast` (nothing is imported).

It knows every import statement at any depth (module level or inside a function), and every string
constant that names a project module ("pipeline.x.y" or a registry's "pipeline.x.y:factory"), so
modules a registry or `importlib` loads by name count too. Used by the layer test, by the DVC-deps
test (every stage's `deps` must cover what it can reach) and by `code_digest`, which salts staged
episodes with the code that records them.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pipeline", "stages", "benchmarks")
_MODULE_STRING = re.compile(r"^(?:%s)(?:\.[A-Za-z_]\w*)+(?::[A-Za-z_][\w.]*)?$" % "|".join(PACKAGES))


@dataclass(frozen=True)
class Import:
    """One reference from a module to a project module: an import statement, or a string naming it."""

    line: int
    module: str
    by_name: bool  # a string constant (registry entry, importlib argument), not an import statement


def module_path(name: str, root: Path = ROOT) -> Path | None:
    """The file of project module `name` (a module or a package's __init__), or None."""
    base = root.joinpath(*name.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p
    return None


def module_name(path: Path, root: Path = ROOT) -> str:
    rel = Path(path).resolve().relative_to(root).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def all_modules(root: Path = ROOT) -> list[str]:
    """Every project module under PACKAGES, sorted."""
    return sorted(module_name(p, root) for pkg in PACKAGES for p in (root / pkg).rglob("*.py"))


@functools.lru_cache(maxsize=None)
def imports_of(name: str, root: Path = ROOT) -> tuple[Import, ...]:
    """Every project module `name` refers to, with the line; ancestors' packages are not listed."""
    path = module_path(name, root)
    if path is None:
        raise KeyError(f"no project module {name!r} under {root}")
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    out: list[Import] = []

    def add(line: int, target: str, by_name: bool = False) -> None:
        if module_path(target, root) is not None:
            out.append(Import(line, target, by_name))

    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node.lineno, alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            add(node.lineno, target)
            for alias in node.names:  # `from pkg import module` imports that module too
                add(node.lineno, f"{target}.{alias.name}")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _MODULE_STRING.match(node.value):
            add(node.lineno, node.value.split(":", 1)[0], by_name=True)
    return tuple(out)


def ancestors(name: str) -> list[str]:
    """`a.b.c` -> [`a`, `a.b`]: the packages Python runs before the module."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def reachable(roots: Iterable[str], by_name: bool = True, root: Path = ROOT) -> set[str]:
    """Every project module that importing `roots` can run: imports at any depth, their packages'
    __init__ modules and (with `by_name`) modules named in strings, transitively."""
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in seen or module_path(name, root) is None:
            continue
        seen.add(name)
        todo += ancestors(name)
        todo += [i.module for i in imports_of(name, root) if by_name or not i.by_name]
    return seen


def files(modules: Iterable[str], root: Path = ROOT) -> list[Path]:
    """The source files of `modules`, relative to `root`, sorted."""
    return sorted(module_path(m, root).relative_to(root) for m in modules)  # type: ignore[union-attr]


def code_digest(*roots: str, root: Path = ROOT) -> str:
    """A short hash of the source of every module `roots` import (statically): staged episodes
    recorded by other code are not reused, so the same params and code always give the same dataset."""
    h = hashlib.sha256()
    for rel in files(reachable(roots, by_name=False, root=root), root):
        h.update(str(rel).encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:16]

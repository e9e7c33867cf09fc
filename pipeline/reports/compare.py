"""The summary rows that changed between two commits: `python -m pipeline.reports.compare A B`
(scripts/compare_commits.sh A B also runs `dvc metrics diff A B`)."""

from __future__ import annotations

import argparse
import json
import subprocess
from collections.abc import Mapping, Sequence
from typing import Any

from pipeline.errors import DexcopilotError
from pipeline.paths import SUMMARY
from pipeline.reports.summary import _fmt_direction, _fmt_ours


def summary_at(rev: str, path: str = SUMMARY.report) -> dict[str, Any] | None:
    """reports/summary.json as committed at `rev`; None if that commit has none (before the report stage)."""
    if subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"], capture_output=True).returncode:
        raise DexcopilotError(f"{rev!r} is not a commit of this repository")
    shown = subprocess.run(["git", "show", f"{rev}:{path}"], capture_output=True, text=True)
    return json.loads(shown.stdout) if shown.returncode == 0 else None


def rows(summary: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    if summary is None:
        return {}
    return {r["key"]: r for t in summary["tables"] for r in t["rows"]} | {r["key"]: r for r in summary.get("pipeline", [])}


def changed(a: Mapping[str, Any] | None, b: Mapping[str, Any] | None) -> list[tuple[str, str, str]]:
    """(row key, A's ours and direction, B's) for every row whose figure or direction differs."""
    ra, rb = rows(a), rows(b)
    cell = lambda r: "absent" if r is None else f"{_fmt_ours(r)}; {_fmt_direction(r)}"  # noqa: E731
    out = []
    for key in list(ra) + [k for k in rb if k not in ra]:
        ca, cb = cell(ra.get(key)), cell(rb.get(key))
        if ca != cb:
            out.append((key, ca, cb))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", help="the older commit (any git revision)")
    parser.add_argument("b", nargs="?", default="HEAD", help="the newer commit (default HEAD)")
    args = parser.parse_args(argv)
    diff = changed(summary_at(args.a), summary_at(args.b))
    if not diff:
        print(f"no summary row changed between {args.a} and {args.b}")
        return 0
    print(f"| row | {args.a} | {args.b} |\n|---|---|---|")
    for key, ca, cb in diff:
        print(f"| {key} | {ca} | {cb} |")
    return 0


if __name__ == "__main__":
    from pipeline.errors import exit_on_error

    exit_on_error(main)

#!/usr/bin/env bash
# The results that changed between two commits: the summary rows (ours, n, interval, direction) whose
# figure differs, then every headline metric DVC tracks. Usage: scripts/compare_commits.sh A [B=HEAD]
# (plots: `dvc plots diff A B` writes dvc_plots/index.html with both revisions' curves and figures).
set -euo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 A [B]   (two git revisions; B defaults to HEAD)" >&2
  exit 2
fi
cd "$(dirname "$0")/.."
# the project's environment (scripts/setup.sh) whether or not it is activated
if [ -x .venv/bin/python ]; then PATH="$PWD/.venv/bin:$PATH"; fi
for tool in python dvc; do
  command -v "$tool" >/dev/null || { echo "$0: '$tool' not found: run 'bash scripts/setup.sh' first" >&2; exit 2; }
done
python -m pipeline.reports.compare "$1" "${2:-HEAD}"
echo
dvc metrics diff "$1" "${2:-HEAD}" --precision 4

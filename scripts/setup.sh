#!/usr/bin/env bash
# Installs everything dexcopilot needs on a fresh machine of this kind: the headless OpenGL
# libraries MuJoCo renders with (EGL, OSMesa as a fallback), uv, and the locked Python environment
# in .venv (Python 3.12 from .python-version). Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing system packages: ${need[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

python3 -m uv --version >/dev/null 2>&1 || python3 -m pip install -q "uv==0.13.14"
# --frozen: install exactly what uv.lock pins; bytecode compiled at install (PYTHONDONTWRITEBYTECODE is set here)
python3 -m uv sync --frozen --compile-bytecode --quiet
echo "setup: .venv ready ($(.venv/bin/python --version))"

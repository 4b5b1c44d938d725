#!/usr/bin/env bash
# Create the virtual environment and install the pinned dependencies.
# Usage: tools/setup.sh <venv-dir> <python-3.11-interpreter>
set -euo pipefail
venv=$1
python=$2

if ! "$python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "error: $python is not Python 3.11 (set PYTHON=/path/to/python3.11)" >&2
  exit 1
fi

# Open3D needs the system library libusb-1.0 at import time.
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  if command -v apt-get >/dev/null 2>&1; then
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    echo "installing libusb-1.0-0 (needed by Open3D)"
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq libusb-1.0-0
  else
    echo "warning: libusb-1.0 is missing and apt-get is not available; install it for Open3D" >&2
  fi
fi

if [ ! -x "$venv/bin/python" ]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
# torch==2.13.0 is pinned in pyproject.toml: the CPU build (any other version pulls CUDA).
"$venv/bin/python" -m pip install --quiet -e '.[test]'
"$venv/bin/python" -m pip check

# MapClosures (map-closures==2.2.0) pins numpy<2.3 and pydantic<2.14, which conflict with the project's pins: it
# gets a venv of its own beside the main one, <venv>-map-closures, with the versions of envs/map_closures.txt. Only
# its worker script runs there (qcsa.admission.map_closures calls it through subprocess).
root=$(cd "$(dirname "$0")/.." && pwd)
mc_venv="${venv%/}-map-closures"
if [ ! -x "$mc_venv/bin/python" ]; then
  "$python" -m venv "$mc_venv"
fi
# Keeps the venv out of git status and out of `ruff check .` (ruff reads .gitignore files; Python 3.13's venv
# writes the same file).
echo '*' > "$mc_venv/.gitignore"
"$mc_venv/bin/python" -m pip install --quiet --upgrade pip
"$mc_venv/bin/python" -m pip install --quiet -r "$root/envs/map_closures.txt"
"$mc_venv/bin/python" -m pip check
# MapClosures' RANSAC seeds every trial from std::random_device: its worker runs with a fixed one preloaded
# (envs/map_closures_random_device.c; qcsa.admission.map_closures, "Determinism"), compiled here into the venv.
cc=${CC:-}
if [ -z "$cc" ]; then
  for candidate in gcc cc clang; do
    if command -v "$candidate" >/dev/null 2>&1; then cc=$candidate; break; fi
  done
fi
if [ -z "$cc" ] && command -v apt-get >/dev/null 2>&1; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "installing gcc (compiles the MapClosures worker's fixed std::random_device)"
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq gcc
  cc=gcc
fi
if [ -z "$cc" ]; then
  echo "error: no C compiler found (gcc, cc or clang; or set CC=...): the MapClosures venv needs" \
    "envs/map_closures_random_device.c compiled to $mc_venv/lib/qcsa_random_device.so, without which its closures" \
    "change between runs (Debian/Ubuntu: apt-get install gcc)" >&2
  exit 1
fi
"$cc" -O2 -shared -fPIC -o "$mc_venv/lib/qcsa_random_device.so" "$root/envs/map_closures_random_device.c"

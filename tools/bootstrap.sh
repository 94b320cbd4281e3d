#!/usr/bin/env bash
# Set up everything fuzzydrive needs on a fresh Debian machine: Debian packages (when root),
# a .venv, and the package installed editable with its test extras. Idempotent and quiet when
# nothing is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
# Debian packages, one per line in tools/apt-packages.txt (comments allowed).
mapfile -t APT_PKGS < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' tools/apt-packages.txt)

PYTHON="$PYTHON" tools/apt-install.sh "${APT_PKGS[@]}" | sed 's/^/bootstrap: /'

if [ ! -x "$VENV/bin/python" ]; then
    echo "bootstrap: creating $VENV with $($PYTHON --version)"
    "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.fuzzydrive-installed"
# Reinstall (which also rebuilds the host-built C++ core) when the project metadata or any
# source compiled into the native library changed since the last install.
changed=$(find pyproject.toml setup.py tools/apt-packages.txt firmware/core firmware/host \
    firmware/generated firmware/hal/host -newer "$stamp" -type f 2>/dev/null | head -n 1 || true)
if [ ! -f "$stamp" ] || [ -n "$changed" ]; then
    echo "bootstrap: installing fuzzydrive (editable) and test tools into $VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip
    "$VENV/bin/python" -m pip install -q -e '.[test,dev,dask]'
    touch "$stamp"
fi

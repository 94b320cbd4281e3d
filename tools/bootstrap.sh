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

missing=()
for p in "${APT_PKGS[@]}"; do
    # python3-venv only matters when the interpreter cannot make a venv by itself.
    if [ "$p" = python3-venv ] && "$PYTHON" -c 'import ensurepip, venv' 2>/dev/null; then
        continue
    fi
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "bootstrap: apt-get install ${missing[*]}"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    else
        echo "bootstrap: missing Debian packages: ${missing[*]}" >&2
        echo "bootstrap: run as root, or: sudo apt-get install ${missing[*]}" >&2
        exit 1
    fi
fi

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
    "$VENV/bin/python" -m pip install -q -e '.[test]'
    touch "$stamp"
fi

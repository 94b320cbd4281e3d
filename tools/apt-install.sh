#!/usr/bin/env bash
# tools/apt-install.sh PKG...: install the Debian packages among PKG that are missing.
# As root with apt-get: installs them. Otherwise: names them and the command, exits 1.
# Without dpkg (not Debian) it checks nothing and exits 0: the build itself then says what is
# missing. Used by tools/bootstrap.sh (everything in tools/apt-packages.txt) and by
# `make firmware` / `make harness` (the AVR toolchain and simavr only).
set -euo pipefail
command -v dpkg-query >/dev/null || exit 0
PYTHON=${PYTHON:-python3}
missing=()
for p in "$@"; do
    # python3-venv only matters when the interpreter cannot make a venv by itself.
    if [ "$p" = python3-venv ] && "$PYTHON" -c 'import ensurepip, venv' 2>/dev/null; then
        continue
    fi
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "apt-get install ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
else
    echo "missing Debian packages: ${missing[*]}" >&2
    echo "run as root, or: sudo apt-get install ${missing[*]}" >&2
    exit 1
fi

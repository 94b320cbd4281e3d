"""Where the simavr harness library comes from, in a checkout and in an installed wheel.

``libfd_simavr.so`` is built from the harness's C sources against the system's libsimavr, so no
wheel can carry it. :func:`find_library` takes, in this order:

1. ``$FUZZYDRIVE_SIMAVR_LIB`` (a file: any build you like);
2. ``build/sim/libfd_simavr.so`` of the checkout this package runs from (``make harness``), when
   it is installed from one (editable install) and that file is current;
3. a build of the packaged sources (``fuzzydrive_sim/data/harness``) in the user's cache
   (``$XDG_CACHE_HOME/fuzzydrive``, default ``~/.cache/fuzzydrive``), made on first use with
   ``$CC`` (default ``cc``) and the same flags as ``make harness``, keyed by the sources' hash.

Nothing depends on the working directory.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from fuzzydrive_sim.resources import harness_sources

__all__ = [
    "CFLAGS",
    "ENV",
    "LIBNAME",
    "LIBS",
    "HarnessUnavailable",
    "build_library",
    "cache_dir",
    "checkout_library",
    "find_library",
]

ENV = "FUZZYDRIVE_SIMAVR_LIB"
LIBNAME = "libfd_simavr.so"
#: The compile flags and libraries of ``make harness`` (firmware/firmware.mk: FW_SIM_CFLAGS,
#: FW_SIM_LIBS; a test checks that they agree).
CFLAGS = (
    "-O2 -std=gnu11 -fPIC -shared -Wall -Wextra -Werror "
    "-I/usr/include/simavr -I/usr/include/simavr/parts"
)
LIBS = "-lsimavrparts -lsimavr -lutil -lpthread"


class HarnessUnavailable(RuntimeError):
    """``libfd_simavr.so`` was not found and could not be built."""


def _sources_hash(sources: list[Path]) -> str:
    h = hashlib.sha256()
    for p in sources:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    h.update((CFLAGS + LIBS).encode())
    return h.hexdigest()[:16]


def checkout_library() -> Path | None:
    """``build/sim/libfd_simavr.so`` of the checkout this package is installed from, if it is
    newer than every harness source (None: not a checkout, not built, or stale)."""
    pkg = Path(__file__).resolve().parent  # <checkout>/sim/fuzzydrive_sim
    root = pkg.parents[1]
    lib = root / "build" / "sim" / LIBNAME
    if not (root / "pyproject.toml").is_file() or not lib.is_file():
        return None
    built = lib.stat().st_mtime
    if any(src.stat().st_mtime > built for src in harness_sources()):
        return None
    return lib


def cache_dir() -> Path:
    """The user's cache folder for built harness libraries."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fuzzydrive"


def build_library(dest_dir: Path | None = None) -> Path:
    """Build the packaged harness sources into ``dest_dir`` (default: the cache); return the path.

    Reuses a build of the same sources and flags. Atomic: a concurrent build by another process
    never leaves a half-written library behind.

    Raises
    ------
    HarnessUnavailable
        No compiler, no libsimavr (install ``libsimavr-dev``), or an unwritable folder.
    """
    sources = [p for p in harness_sources() if p.suffix == ".c"]
    if not sources:
        raise HarnessUnavailable("the harness sources are not installed with fuzzydrive_sim")
    out_dir = (dest_dir or cache_dir()) / f"simavr-{_sources_hash(harness_sources())}"
    lib = out_dir / LIBNAME
    if lib.is_file():
        return lib
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise HarnessUnavailable(
            f"{LIBNAME} not built and no C compiler ({cc}) to build it: install gcc and "
            f"libsimavr-dev, or set {ENV}"
        )
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=out_dir)
        os.close(fd)
    except OSError as exc:
        raise HarnessUnavailable(f"cannot build {LIBNAME} in {out_dir}: {exc.strerror}") from None
    cmd = [cc, *shlex.split(CFLAGS), *map(str, sources), "-o", tmp, *shlex.split(LIBS)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            first = (done.stderr.strip().splitlines() or ["(no output)"])[0]
            raise HarnessUnavailable(
                f"building {LIBNAME} failed ({first}); install libsimavr-dev, or set {ENV}"
            )
        os.replace(tmp, lib)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return lib


def find_library() -> Path:
    """The harness library to load (see the module docstring for the order).

    Raises
    ------
    HarnessUnavailable
        ``$FUZZYDRIVE_SIMAVR_LIB`` names no file, or no library exists and none can be built.
    """
    env = os.environ.get(ENV)
    if env:
        p = Path(env)
        if p.is_file():
            return p
        raise HarnessUnavailable(f"{ENV}={env}: no such file (run `make harness`)")
    return checkout_library() or build_library()

"""Build of the native control core: firmware/core + firmware/host as ``fuzzydrive._fdcore``.

The library is plain C++ loaded with ctypes (no Python C-API). Project metadata lives in
pyproject.toml; this file only declares the extension. The sources' fingerprint is compiled in
(FD_SOURCE_HASH) so that ``fuzzydrive.native.load()`` can refuse a stale library.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import Extension, setup

ROOT = Path(__file__).resolve().parent
FIRMWARE = ROOT / "firmware"


def _load_srchash():  # type: ignore[no-untyped-def]
    # Loaded by path: importing the fuzzydrive package here would need its dependencies.
    spec = importlib.util.spec_from_file_location(
        "_fd_srchash", ROOT / "host" / "fuzzydrive" / "native" / "srchash.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sources() -> list[str]:
    core = sorted(FIRMWARE.glob("core/**/*.cpp"))
    host = sorted(FIRMWARE.glob("host/*.cpp"))
    return [p.relative_to(ROOT).as_posix() for p in core + host]


SOURCE_HASH = _load_srchash().source_hash(FIRMWARE)

fdcore = Extension(
    "fuzzydrive._fdcore",
    sources=_sources(),
    include_dirs=["firmware/core", "firmware/generated", "firmware/hal/host"],
    define_macros=[("FD_SOURCE_HASH", f'"{SOURCE_HASH}"'), ("FD_HOST", "1")],
    extra_compile_args=["-std=c++14", "-Wall", "-Wextra", "-Werror", "-O2"],
    language="c++",
    # Every input is listed so that an edited header triggers a rebuild.
    depends=[p.relative_to(ROOT).as_posix() for p in _load_srchash().source_files(FIRMWARE)],
)

setup(ext_modules=[fdcore])

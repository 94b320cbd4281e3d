"""Fingerprint of the C++ sources compiled into the native core (shared by setup.py and load())."""

from __future__ import annotations

import hashlib
from pathlib import Path

#: Globs, relative to the firmware/ folder, of every file that goes into ``fuzzydrive._fdcore``.
SOURCE_GLOBS = (
    "core/**/*.h",
    "core/**/*.cpp",
    "generated/*.h",
    "hal/host/*.h",
    "host/*.cpp",
)


def source_files(firmware_dir: Path) -> list[Path]:
    """All native sources and headers under ``firmware_dir``, sorted by relative path."""
    files: set[Path] = set()
    for pattern in SOURCE_GLOBS:
        files.update(p for p in firmware_dir.glob(pattern) if p.is_file())
    return sorted(files, key=lambda p: p.relative_to(firmware_dir).as_posix())


def source_hash(firmware_dir: Path) -> str:
    """sha256 (first 16 hex digits) over the relative paths and contents of the sources."""
    h = hashlib.sha256()
    for path in source_files(firmware_dir):
        h.update(path.relative_to(firmware_dir).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]

"""The native library is built, current, and refuses to load when stale."""

from __future__ import annotations

import ctypes

import pytest

from fuzzydrive import native
from fuzzydrive.native import library, srchash


def test_library_matches_sources(lib: ctypes.CDLL) -> None:
    fw = native.firmware_dir()
    assert fw is not None
    assert lib.fd_source_hash().decode() == srchash.source_hash(fw)
    assert lib.fd_abi_version() == 1


def test_stale_library_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("FUZZYDRIVE_SKIP_STALE_CHECK", raising=False)
    monkeypatch.setattr(library, "source_hash", lambda _fw: "0000000000000000")
    native.load.cache_clear()
    try:
        with pytest.raises(native.StaleLibraryError, match="make setup"):
            native.load()
    finally:
        monkeypatch.undo()
        native.load.cache_clear()
    native.load()


def test_every_source_is_hashed() -> None:
    fw = native.firmware_dir()
    assert fw is not None
    names = {p.relative_to(fw).as_posix() for p in srchash.source_files(fw)}
    assert {"core/pid.cpp", "core/app.h", "generated/gain_table.h", "host/core_abi.cpp"} <= names

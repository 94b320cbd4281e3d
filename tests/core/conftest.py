"""Fixtures of the control-core tests (all through the native library)."""

from __future__ import annotations

import ctypes

import pytest

from fuzzydrive import native


@pytest.fixture(scope="session")
def lib() -> ctypes.CDLL:
    return native.load()


@pytest.fixture(autouse=True)
def _fresh_eeprom(lib: ctypes.CDLL) -> None:
    # The host EEPROM image is process-global: every test starts erased (0xFF) and writable.
    lib.fd_eeprom_erase()
    lib.fd_eeprom_fail_writes(0)

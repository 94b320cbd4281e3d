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
    # Every core has its own EEPROM; the process-wide image (used while no core's is selected,
    # e.g. by the params module's direct entry points) starts erased and writable too.
    lib.fd_eeprom_select(None)
    lib.fd_eeprom_erase()
    lib.fd_eeprom_fail_writes(0)

"""Fixtures of the protocol tests: the codec and the host-built library (fuzzydrive.native)."""

from __future__ import annotations

import importlib

import pytest

from fuzzydrive.protocol import DEFAULT, Codec

from .helpers import ProtoLib


@pytest.fixture(scope="session")
def codec() -> Codec:
    return DEFAULT


@pytest.fixture(scope="session")
def lib() -> ProtoLib:
    """fd_proto_* of the host library; skipped only when fuzzydrive.native does not exist."""
    try:
        native = importlib.import_module("fuzzydrive.native")
    except ModuleNotFoundError as exc:
        if exc.name not in ("fuzzydrive.native", "fuzzydrive"):
            raise
        pytest.skip("fuzzydrive.native (the host build of firmware/core) is not installed")
    return ProtoLib(native.load())

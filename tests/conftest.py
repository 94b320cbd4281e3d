"""Shared fixtures: repository paths."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def rules_dir() -> Path:
    return ROOT / "rules"


@pytest.fixture
def data_dir() -> Path:
    return ROOT / "tests" / "data"

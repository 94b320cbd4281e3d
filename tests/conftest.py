"""Shared fixtures: repository paths; the Hypothesis profile of the suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent

# The suite's property tests are reproducible (the same examples every run, no example
# database) and have no per-example deadline: a deadline measures the machine's load, not the
# code. HYPOTHESIS_PROFILE=explore draws new examples each run, many more of them.
settings.register_profile("ci", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", max_examples=2000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def rules_dir() -> Path:
    return ROOT / "rules"


@pytest.fixture
def data_dir() -> Path:
    return ROOT / "tests" / "data"

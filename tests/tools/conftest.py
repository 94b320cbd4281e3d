"""Fixtures of the host-tool tests: the simulator's robot on a pty."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.tools.simbot import SimBot


@pytest.fixture
def bot(tmp_path: Path) -> Iterator[SimBot]:
    with SimBot(link=tmp_path / "robot", speed=5.0) as b:
        yield b

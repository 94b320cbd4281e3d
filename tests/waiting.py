"""Waiting on a condition instead of sleeping a fixed time: `wait_until`."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

#: How long a condition may take before the test fails [s]: generous, because only a broken
#: program takes it (a loaded machine is slower, never this slow); a test that passes never
#: waits longer than its condition needs.
PATIENCE_S = 30.0


def wait_until(
    cond: Callable[[], object], what: str, timeout_s: float = PATIENCE_S, poll_s: float = 0.01
) -> None:
    """Return as soon as ``cond()`` is true; fail the test (AssertionError) after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(poll_s)


def rows_in(path: Path) -> int:
    """Telemetry rows written so far to the CSV log ``path`` (0 while it does not exist)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return 0
    return sum(1 for line in text.splitlines() if line and line[0].isdigit())

"""Pacing of simulated time against the wall clock, shared by the pty server and ``sim://``."""

from __future__ import annotations

import math
import time
from collections.abc import Callable


def parse_speed(text: str) -> float:
    """Speed factor from ``"1"``, ``"max"`` or a positive number (simulated s per wall s).

    Returns ``math.inf`` for ``max``.

    Raises
    ------
    ValueError
        Not ``max`` and not a positive finite number.
    """
    t = str(text).strip().lower()
    if t == "max":
        return math.inf
    try:
        v = float(t)
    except ValueError:
        raise ValueError(f"speed {text!r}: expected 1, max or a positive number") from None
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"speed {text!r}: expected 1, max or a positive number")
    return v


class Pacer:
    """Says how many control ticks are due at a finite speed factor.

    Parameters
    ----------
    period_s : float
        Simulated duration of one tick [s].
    speed : float
        Simulated seconds per wall second (finite).
    max_lag_s : float
        When the simulation falls behind the wall clock by more than this [wall s], the
        schedule is reset instead of running a burst of catch-up ticks (counted in ``slips``).
    clock : callable
        Wall clock [s] (``time.monotonic``).
    """

    def __init__(
        self,
        period_s: float,
        speed: float,
        max_lag_s: float = 0.5,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not math.isfinite(speed):
            raise ValueError("Pacer needs a finite speed")
        self.wall_period = period_s / speed
        self.max_lag = max_lag_s
        self.clock = clock
        self.t0 = clock()
        self.done = 0
        self.slips = 0

    def due(self) -> int:
        """Ticks to run now (and counts them as done)."""
        now = self.clock()
        n = int((now - self.t0) / self.wall_period) - self.done
        if n * self.wall_period > self.max_lag:
            self.slips += 1
            self.t0 = now - self.done * self.wall_period
            n = 0
        n = max(n, 0)
        self.done += n
        return n

    def until_next(self) -> float:
        """Wall time until the next tick is due [s] (>= 0)."""
        return max(0.0, self.t0 + (self.done + 1) * self.wall_period - self.clock())

"""Watching a trajectory run: `TrajectoryWatch` tells from telemetry when it has ended.

`TrajectorySpec` (the trajectory in SI units) lives in `fuzzydrive.protocol.trajectory`.
"""

from __future__ import annotations

from typing import Protocol

from fuzzydrive.protocol import Message, enum_name
from fuzzydrive.protocol.trajectory import TrajectoryError, TrajectorySpec

__all__ = ["END_STATES", "TrajectoryError", "TrajectorySpec", "TrajectoryWatch"]

END_STATES = {"done", "aborted", "timeout"}


class _Recording(Protocol):
    @property
    def last(self) -> Message | None: ...
    @property
    def elapsed_s(self) -> float: ...


class TrajectoryWatch:
    """Tells from telemetry when a trajectory has ended, then waits a tail; a `record` stop.

    The trajectory has ended when, after it was seen running, it reports done/aborted/timeout,
    or when the robot is e-stopped or faulted. ``outcome`` is "running" until then, afterwards
    the trajectory state or the safety state that ended it.
    """

    def __init__(self, tail_s: float) -> None:
        self.tail_s = tail_s
        self.outcome = "running"
        self._seen_running = False
        self._ended_at: float | None = None

    def __call__(self, r: _Recording) -> bool:
        t = r.last
        if t is None:
            return False
        ts = enum_name("TrajectoryState", t["traj_state"])
        state = enum_name("SafetyState", t["state"])
        if ts == "running":
            self._seen_running = True
        if self._ended_at is None and (
            state in ("estop", "fault") or (self._seen_running and ts in END_STATES)
        ):
            self._ended_at = r.elapsed_s
            self.outcome = state if state in ("estop", "fault") else ts
            if state == "fault" and "fault" in t.fields:  # the code, from TELEMETRY_DIAG
                self.outcome = f"fault ({enum_name('FaultCode', t['fault'])})"
        return self._ended_at is not None and r.elapsed_s >= self._ended_at + self.tail_s

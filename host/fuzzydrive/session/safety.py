"""Leaving a robot safe: `safe_disarm`, which every session ends with."""

from __future__ import annotations

import time
from typing import Protocol

from fuzzydrive.client import Connection, LinkError, PortError

#: How long a disarm waits for a lost port to return [s].
REOPEN_S = 3.0


class _Writable(Protocol):
    def write(self, s: str, /) -> int: ...


def safe_disarm(conn: Connection, out: _Writable) -> bool:
    """Send DISARM (reopening a lost port first, twice at most); True when ACKed.

    Says "disarmed" on ``out``, or a warning to power the motors off when it could not.
    """
    for attempt in range(2):
        try:
            if conn.port is None:
                conn.reopen(give_up_at=time.monotonic() + REOPEN_S)
            conn.command("DISARM")
            print("fuzzydrive: disarmed", file=out)
            return True
        except (LinkError, PortError, OSError) as exc:
            if attempt == 1:
                print(
                    f"fuzzydrive: WARNING: could not disarm ({exc}): power the motors off", file=out
                )
    return False

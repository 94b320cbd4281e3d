"""The keep-alive of a recording host (`fuzzydrive.session.recorder.record`).

A host that only listens sends STATUS_REQUEST every KEEPALIVE_S of robot time; one whose STATUS
does not come back (lost on a noisy link) is repeated after KEEPALIVE_REPEAT_S, so that several
lost in a row do not let the robot's host_timeout disarm it. The in-process simulator at full
speed keeps robot time independent of this machine's load.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from fuzzydrive.client import Connection
from fuzzydrive.protocol import DEFAULT, Message
from fuzzydrive.session.recorder import KEEPALIVE_S, KeepAlive, Recorder, record


def _keepalives(tmp_path: Path, lose_status: bool) -> np.ndarray:
    """Robot times [s] at which record() sent STATUS_REQUEST over 2 s."""
    sent: list[float] = []
    with Connection("sim://?seed=1&speed=max") as conn:
        rec = Recorder(conn, tmp_path / "k.csv", reconnect=False)
        send, pump = conn.send, rec.pump

        def counting_send(name: str, /, **fields: int) -> int:
            if name == "STATUS_REQUEST":
                sent.append(rec.elapsed_s)
            return send(name, **fields)

        def lossy_pump(*args: Any, **kwargs: Any) -> Any:
            got = pump(*args, **kwargs)
            return [r for r in got if r.msg.name != "STATUS"] if lose_status else got

        conn.send = counting_send  # type: ignore[method-assign]
        rec.pump = lossy_pump  # type: ignore[method-assign]
        rec.start()
        assert record(conn, rec, 2.0, 5.0, keepalive_s=KEEPALIVE_S) is None
        rec.finish()
    return np.array(sent)


def test_an_answered_keepalive_goes_every_keepalive_period(tmp_path: Path) -> None:
    sent = _keepalives(tmp_path, lose_status=False)
    assert len(sent) >= 2.0 / KEEPALIVE_S - 2
    # not repeated while answered (a wall-clock keep-alive may come early on a loaded machine)
    assert np.median(np.diff(sent)) >= KEEPALIVE_S - 0.02


def test_an_unanswered_keepalive_is_repeated_soon(tmp_path: Path) -> None:
    # Four lost in a row must still leave the robot (host_timeout 1 s by default) a fifth:
    # repeats at most every 0.12 s of robot time. The numbers are the requirement, not the
    # module's constants, so that a slower repeat fails here.
    sent = _keepalives(tmp_path, lose_status=True)
    assert len(sent) >= 2.0 / 0.12
    assert np.max(np.diff(sent)) <= 0.12 + 1e-9


def _status() -> Message:
    return Message("STATUS", DEFAULT.message_def("STATUS").id, 0, {})


def test_keepalive_schedule_robot_time_wall_backstop_and_repeat() -> None:
    # The schedule that record() and the ground station share, on explicit clocks.
    k = KeepAlive(0.2, repeat_s=0.08)
    assert k.due(5.0, now=0.0)  # nothing sent yet: at once
    k.sent(5.0, now=0.0)
    assert not k.due(5.05, now=0.05)
    assert k.due(5.08, now=0.08)  # its STATUS has not come back: repeat
    k.sent(5.08, now=0.08)
    k.saw(_status())
    assert not k.due(5.2, now=0.2)  # answered: the next one a period after the last
    assert k.due(5.28, now=0.1)  # robot time ran ahead (a fast simulator)
    assert k.due(5.1, now=0.28)  # no telemetry / the robot's clock went back: wall time
    start = KeepAlive(0.2, start_s=0.0)
    assert not start.due(0.1, now=time.monotonic())  # counted from the start
    assert start.due(0.2)

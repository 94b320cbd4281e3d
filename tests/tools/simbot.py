"""The simulator's robot on a real pty for the host-tool tests: :class:`SimBot`.

The robot is :func:`fuzzydrive_sim.robot.build_robot` (the simulator's plant and the firmware's
own core), served by :class:`fuzzydrive_sim.server.PtyServer` in a background thread; ``link``
is the server's ``--link`` symlink to the slave. Nothing here models the robot: the helper only
adds the test's view of the simulator's own record.

* ``sent``: every TELEMETRY, TELEMETRY_DIAG and SIM_GROUND_TRUTH message the robot produced,
  decoded from the bytes of each :meth:`SimRobot.tick` (the robot's own record, connected
  client or not);
* ``on_frame``: called with every frame the robot received from the host;
* :meth:`core_state`: the core's state, read between two ticks;
* :meth:`reboot`: the firmware restarts (watchdog, brown-out) while the port stays open.

:meth:`stop` stops the server and closes the pty's master (the port vanishes; the link is
removed); a new :class:`SimBot` on the same ``link`` is a rebooted robot on the same path.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from fuzzydrive.protocol import DEFAULT, Message

RECORDED = ("TELEMETRY", "TELEMETRY_DIAG", "SIM_GROUND_TRUTH")


@dataclass
class SimBot:
    """A simulated robot on a pty, at ``speed`` simulated seconds per wall second.

    ``disturbance`` (preset name) and ``overrides`` (``section.key=value``, as ``--set``) are
    passed to :func:`fuzzydrive_sim.robot.build_robot`.
    """

    link: Path
    speed: float = 5.0
    seed: int = 1
    disturbance: str | None = None
    overrides: tuple[str, ...] = ()
    on_frame: Callable[[Message], None] | None = None
    robot: Any = None
    server: Any = None
    _thread: threading.Thread | None = None
    _error: BaseException | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _tx: list[bytes] = field(default_factory=list)
    _sent: list[Message] = field(default_factory=list)
    _n_decoded: int = 0
    _tx_decoder: Any = field(default_factory=DEFAULT.decoder)

    def start(self) -> SimBot:
        pytest.importorskip("fuzzydrive_sim.server", reason="simulator (fuzzydrive_sim) absent")
        from fuzzydrive_sim.robot import build_robot
        from fuzzydrive_sim.server import PtyServer

        robot: Any = build_robot(  # Any: its tick and receive are wrapped below
            disturbance=self.disturbance, seed=self.seed, overrides=list(self.overrides)
        )
        tick, receive = robot.tick, robot.receive
        rx_decoder = DEFAULT.decoder()

        def recorded_tick() -> bytes:
            with self._lock:
                out: bytes = tick()
            self._tx.append(out)
            return out

        def observed_receive(data: bytes) -> None:
            if self.on_frame is not None:
                for m in rx_decoder.feed(data):
                    self.on_frame(m)
            receive(data)

        robot.tick, robot.receive = recorded_tick, observed_receive
        self.robot = robot
        self.server = PtyServer(robot, speed=self.speed, link=self.link)
        self._thread = threading.Thread(target=self._serve, name="simbot", daemon=True)
        self._thread.start()
        return self

    def _serve(self) -> None:
        try:
            self.server.serve()
        except BaseException as exc:  # reported by stop()
            self._error = exc

    def stop(self) -> None:
        """Stop serving and close the pty (the link is removed): the port vanishes."""
        if self.server is None:
            return
        self.server.stop()
        if self._thread is not None:
            self._thread.join(5)
            assert not self._thread.is_alive(), "the simulator's pty server did not stop"
        self.server.close()
        self.server = None
        if self._error is not None:
            raise RuntimeError("the simulator's pty server failed") from self._error

    def __enter__(self) -> SimBot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def sent(self) -> list[Message]:
        """TELEMETRY, TELEMETRY_DIAG and SIM_GROUND_TRUTH messages as the robot sent them, in
        order."""
        n = len(self._tx)
        if n > self._n_decoded:
            data = b"".join(self._tx[self._n_decoded : n])  # one stream: a frame may span ticks
            self._sent += [m for m in self._tx_decoder.feed(data) if m.name in RECORDED]
            self._n_decoded = n
        return self._sent

    def reboot(self, reset_cause: int = 3) -> None:
        """The MCU restarts (watchdog by default) with the port still open: a new firmware core
        between two ticks; it boots disarmed, its clock from 0, and sends its boot HELLO."""
        from fuzzydrive.native import Core

        with self._lock:
            old = self.robot.core  # the same robot: its EEPROM survives the restart
            self.robot.core = Core(reset_cause=reset_cause, simulator=True, eeprom=old.eeprom)

    def core_state(self) -> dict[str, Any]:
        """The firmware core's ``state()``, taken between two ticks of the server."""
        with self._lock:
            state: dict[str, Any] = self.robot.core.state()
        return state

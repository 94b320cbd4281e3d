"""The simulated robot on a pseudo-terminal: ``fuzzydrive sim``.

One thread, one ``poll`` loop on the pty master (raw mode, non-blocking):

* **Clients.** While no client has the slave open the master reports POLLHUP (reads give EIO).
  The robot stays alive; on a new connection the server asks the core for a HELLO (as a
  host would; the boot HELLO instead if it was never delivered). When a client leaves, the
  bytes it did not read are flushed so the next client starts clean.
* **``--speed max``**: a tick runs only when the server's own output buffer is empty and the
  kernel accepts more (POLLOUT): simulated time advances as fast as the reader consumes, at
  most the pty's kernel buffering (about 4 KB + 20 KB, a few seconds of simulated telemetry)
  ahead of it. With no client connected, time stands still.
* **Finite ``--speed``** (``1`` = real time): ticks follow the wall clock whether or not a
  client reads; output a client does not read is dropped by whole ticks beyond
  ``out_limit`` bytes (counted), like a UART into a USB adapter nobody reads.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import select
import signal
import sys
import termios
import tty
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TextIO

from fuzzydrive_sim.pacing import Pacer
from fuzzydrive_sim.ptylink import make_link, remove_link
from fuzzydrive_sim.robot import Robot


class _Stop(Exception):
    """Raised by the SIGTERM handler to leave the loop."""


@dataclass
class ServerStats:
    """Counters of a server run."""

    ticks: int = 0
    connects: int = 0
    disconnects: int = 0
    bytes_out: int = 0
    bytes_in: int = 0
    dropped_ticks: int = 0


@dataclass
class PtyServer:
    """Serve one simulated robot on a pty.

    Parameters
    ----------
    robot : Robot
        The robot (`SimRobot`, or `fuzzydrive_sim.pil.PilRobot`).
    speed : float
        Simulated seconds per wall second; ``math.inf`` = as fast as the reader consumes.
    link : Path, optional
        Symlink to the slave device, created on start, removed on exit.
    out_limit : int
        Output the server itself buffers [bytes] (paced mode: beyond it ticks are dropped).
    max_chunk : int
        ``--speed max``: ticks are run in batches of about this many output bytes [bytes].
    """

    robot: Robot
    speed: float = 1.0
    link: Path | None = None
    out_limit: int = 4096
    max_chunk: int = 2048
    stats: ServerStats = field(default_factory=ServerStats)

    def __post_init__(self) -> None:
        self.master, slave = os.openpty()
        self.port = os.ttyname(slave)
        tty.setraw(self.master)  # termios ioctls on the master apply to the slave side
        attrs = termios.tcgetattr(self.master)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(self.master, termios.TCSANOW, attrs)
        os.close(slave)
        os.set_blocking(self.master, False)
        self._out = bytearray()
        self._connected = False
        self._stopped = False
        if self.link is not None:
            make_link(self.link, self.port)

    def close(self) -> None:
        """Remove the link (if it still points to this pty) and close the master."""
        remove_link(self.link, self.port)
        with contextlib.suppress(OSError):
            os.close(self.master)

    def stop(self) -> None:
        """Ask :meth:`serve` to return (from another thread)."""
        self._stopped = True

    # ---- helpers ----
    def _hup(self) -> bool:
        p = select.poll()
        p.register(self.master, select.POLLIN)
        ev = p.poll(0)
        return bool(ev and ev[0][1] & select.POLLHUP)

    def _flush_slave(self) -> None:
        """Discard what the departed client left unread (kernel buffers of the slave)."""
        with contextlib.suppress(OSError):
            fd = os.open(self.port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            try:
                termios.tcflush(fd, termios.TCIOFLUSH)
            finally:
                os.close(fd)

    def _on_connect(self) -> None:
        self._connected = True
        self.stats.connects += 1
        boot = self.robot.take_boot()  # the boot HELLO, if no tick has sent it yet
        if boot:
            self._out[:0] = boot
        else:
            self.robot.request_hello()

    def _on_disconnect(self) -> None:
        self._connected = False
        self._out.clear()
        self._flush_slave()
        # counted last: whoever waits for the departure finds what the client left unread
        # gone (else a client that comes back at once reads the old session's tail first)
        self.stats.disconnects += 1

    def _tick(self) -> None:
        data = self.robot.tick()
        self.stats.ticks += 1
        if not self._connected:
            return  # nobody listening: the bytes are lost, as on a UART
        if math.isfinite(self.speed) and len(self._out) + len(data) > self.out_limit:
            self.stats.dropped_ticks += 1
            return
        self._out += data

    def _write(self) -> bool:
        """Write what the kernel takes; False when it takes nothing more (or on HUP)."""
        while self._out:
            try:
                n = os.write(self.master, self._out)
            except BlockingIOError:
                return False
            except OSError as exc:
                if exc.errno == errno.EIO:
                    return False
                raise
            self.stats.bytes_out += n
            del self._out[:n]
        return True

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                return
            except OSError as exc:
                if exc.errno == errno.EIO:
                    return
                raise
            if not data:
                return
            self.stats.bytes_in += len(data)
            self.robot.receive(data)

    # ---- the loop ----
    def serve(self) -> None:
        """Serve until :meth:`stop`, SIGTERM or Ctrl-C (KeyboardInterrupt propagates)."""
        paced = math.isfinite(self.speed)
        pacer = Pacer(self.robot.period_ms / 1000.0, self.speed) if paced else None
        poller = select.poll()
        while not self._stopped:
            if self._hup():
                if self._connected:
                    self._on_disconnect()
                if pacer is not None:
                    for _ in range(pacer.due()):
                        self._tick()
                    wait = min(pacer.until_next(), 0.05)
                else:
                    wait = 0.05
                select.select([], [], [], wait)
                continue
            if not self._connected:
                self._on_connect()
            self._read()
            if pacer is not None:
                for _ in range(pacer.due()):
                    self._tick()
                self._write()
                timeout_ms = max(1, min(50, math.ceil(pacer.until_next() * 1000)))
            else:
                # as fast as the reader consumes: tick (in batches of about max_chunk bytes,
                # to save syscalls) only when everything written so far was accepted
                rounds = 8
                while rounds and self._write():
                    while len(self._out) < self.max_chunk:
                        self._tick()
                    rounds -= 1
                timeout_ms = 0 if not self._out else 50
            mask = select.POLLIN | (select.POLLOUT if self._out else 0)
            poller.register(self.master, mask)
            with contextlib.suppress(InterruptedError):
                poller.poll(timeout_ms)


def serve_forever(
    server: PtyServer,
    out: TextIO = sys.stdout,
    err: TextIO = sys.stderr,
    prog: str = "fuzzydrive sim",
) -> int:
    """Print the port, serve until Ctrl-C or SIGTERM, clean up; the exit status."""

    def _term(signum: int, frame: FrameType | None) -> None:
        raise _Stop()

    old = signal.signal(signal.SIGTERM, _term)
    try:
        print(server.port, file=out, flush=True)
        r = server.robot
        speed = "max" if math.isinf(server.speed) else f"{server.speed:g}"
        link = f", link {server.link}" if server.link else ""
        print(
            f"{prog}: robot {r.params.name!r}, seed {r.seed}, speed {speed}{link}; Ctrl-C to stop",
            file=err,
            flush=True,
        )
        with contextlib.suppress(KeyboardInterrupt, _Stop):
            server.serve()
    finally:
        signal.signal(signal.SIGTERM, old)
        server.close()
        s = server.stats
        print(
            f"{prog}: stopped after {s.ticks} ticks ({s.ticks * r.period_ms / 1000:.1f} "
            f"s simulated), {s.connects} connection(s), {s.bytes_out} B out, {s.bytes_in} B in",
            file=err,
            flush=True,
        )
    return 0

"""A real pseudo-terminal that serves crafted bytes, for the link-layer tests: :class:`CraftedPort`.

No robot and no plant: whenever the host writes something, the port answers with ``reply``
(e.g. a HELLO from a firmware built from another protocol definition); with ``reply=None`` it
reads and discards everything (a silent port). The slave side is kept open by the port itself,
so the device exists for as long as the port is served; ``link`` gets a symlink to it.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty
from pathlib import Path


class CraftedPort:
    """Serve ``reply`` on an ``os.openpty()`` pair (raw mode) in a background thread."""

    def __init__(self, link: Path | None = None, reply: bytes | None = None) -> None:
        self.link = link
        self.reply = reply
        self.path = ""
        self.received = bytearray()
        self._master = self._slave = -1
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> CraftedPort:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        if self.link is not None:
            self.link.unlink(missing_ok=True)
            self.link.symlink_to(self.path)
        self._thread = threading.Thread(target=self._run, name="craftedport", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
        for fd in (self._master, self._slave):
            if fd >= 0:
                os.close(fd)
        self._master = self._slave = -1
        if self.link is not None:
            self.link.unlink(missing_ok=True)

    def __enter__(self) -> CraftedPort:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.02)
            if not ready:
                continue
            try:
                data = os.read(self._master, 4096)
            except (BlockingIOError, OSError):
                continue
            self.received += data
            if data and self.reply is not None:
                with contextlib.suppress(BlockingIOError):
                    os.write(self._master, self.reply)

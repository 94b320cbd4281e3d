"""A pseudo-terminal as a robot's serial port, and the symlink that gives it a stable name.

`RawPty` is the pty of the bare-MCU simulator (`fuzzydrive simavr --bare`) and of the
fault-injecting proxy: raw mode, the slave held open so that the port stays valid while no
client has it open. `make_link` and `remove_link` are shared with `PtyServer`, which closes its
slave to see a client hang up.
"""

from __future__ import annotations

import contextlib
import os
import termios
import tty
from pathlib import Path


def make_link(link: Path, target: str) -> None:
    """Make ``link`` a symlink to ``target``, replacing an old symlink but never a file."""
    if link.is_symlink():
        link.unlink()
    elif link.exists():
        raise FileExistsError(f"--link {link}: exists and is not a symlink")
    link.symlink_to(target)


def remove_link(link: Path | None, target: str) -> None:
    """Remove ``link`` if it still points to ``target`` (another process may own it now)."""
    if link is not None and link.is_symlink():
        with contextlib.suppress(OSError):
            if os.readlink(link) == target:
                link.unlink()


class RawPty:
    """A raw pty; ``path`` is the slave device for the client, ``master`` the simulator's end.

    Parameters
    ----------
    link : Path, optional
        Also make this path a symlink to the slave (replaced if it is a symlink already).
    blocking : bool
        Whether reads and writes on ``master`` block.
    """

    def __init__(self, link: Path | None = None, *, blocking: bool = True) -> None:
        self.master, self._slave = os.openpty()
        try:
            tty.setraw(self._slave, termios.TCSANOW)
            os.set_blocking(self.master, blocking)
            self.path = os.ttyname(self._slave)
            self.link = link
            if link is not None:
                make_link(link, self.path)
        except BaseException:
            self._close_fds()
            raise

    def _close_fds(self) -> None:
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)

    def close(self) -> None:
        """Remove the symlink (if it is still this pty's) and close both ends."""
        remove_link(self.link, self.path)
        self._close_fds()

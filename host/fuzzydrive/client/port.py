"""Opening a port: pyserial URLs, the simulator's ``sim://`` scheme, finding an Arduino."""

from __future__ import annotations

import errno
import importlib
import os
import re
import sys
from dataclasses import dataclass
from typing import Any, TextIO

import serial
import serial.tools.list_ports

#: Link speed of the firmware (docs/protocol.md).
BAUD = 115200

#: (VID, PID) -> board, for USB serial adapters found on Arduino Unos and clones.
KNOWN_BOARDS: dict[tuple[int, int], str] = {
    (0x2341, 0x0043): "Arduino Uno R3",
    (0x2341, 0x0001): "Arduino Uno",
    (0x2341, 0x0243): "Arduino Uno R3 (16U2)",
    (0x2A03, 0x0043): "Arduino Uno R3 (arduino.org)",
    (0x2341, 0x0069): "Arduino Uno R4",
    (0x1A86, 0x7523): "CH340 USB-serial (Uno clone)",
    (0x1A86, 0x5523): "CH341 USB-serial (Uno clone)",
    (0x0403, 0x6001): "FTDI FT232R USB-serial",
    (0x0403, 0x6015): "FTDI FT231X USB-serial",
    (0x10C4, 0xEA60): "CP210x USB-serial",
}


class PortError(Exception):
    """A port could not be found or opened (the message says what to do)."""


@dataclass(frozen=True)
class Candidate:
    """A serial device that looks like an Arduino.

    Attributes
    ----------
    device : str
        Device path, e.g. ``/dev/ttyACM0``.
    board : str
        What the VID/PID says it is.
    description : str
        pyserial's description of the device.
    """

    device: str
    board: str
    description: str


def find_arduinos() -> list[Candidate]:
    """Serial devices whose USB VID/PID is a known Uno or Uno-clone adapter (sorted by path)."""
    found: list[Candidate] = []
    for info in serial.tools.list_ports.comports():
        vid, pid = getattr(info, "vid", None), getattr(info, "pid", None)
        if vid is None or pid is None:
            continue
        board = KNOWN_BOARDS.get((int(vid), int(pid)))
        if board is not None:
            found.append(Candidate(str(info.device), board, str(info.description)))
    return sorted(found, key=lambda c: c.device)


def choose_port(url: str | None, log: TextIO | None = None) -> str:
    """The URL to open: ``url`` itself, or the first Arduino found (said on ``log``).

    Raises
    ------
    PortError
        No ``url`` and no Arduino-like device.
    """
    if url:
        return url
    found = find_arduinos()
    if not found:
        raise PortError(
            "no --port given and no Arduino found (looked for USB VID/PID of Uno, CH340, FTDI and "
            "CP210x adapters); plug the robot in, or give --port (a device like /dev/ttyACM0, the "
            "simulator's pty from `fuzzydrive sim`, or a URL like sim://?seed=1)"
        )
    chosen = found[0]
    out = log if log is not None else sys.stderr
    others = f" ({len(found) - 1} other candidate(s): use --port to choose)" if found[1:] else ""
    print(
        f"fuzzydrive: using {chosen.device}: {chosen.board} [{chosen.description}]{others}",
        file=out,
    )
    return chosen.device


_sim_state = {"registered": False}


def ensure_sim_scheme() -> None:
    """Register the simulator's ``sim://`` pyserial scheme (imported lazily, once).

    Raises
    ------
    PortError
        The simulator package ``fuzzydrive_sim`` is not installed or has no ``register()``.
    """
    if _sim_state["registered"]:
        return
    errors: list[str] = []
    for modname in ("fuzzydrive_sim.urls", "fuzzydrive_sim"):
        try:
            mod = importlib.import_module(modname)
        except ImportError as exc:
            errors.append(f"{modname}: {exc}")
            continue
        register = getattr(mod, "register", None)
        if callable(register):
            register()
            _sim_state["registered"] = True
            return
        errors.append(f"{modname}: no register()")
    raise PortError(
        "sim:// needs the simulator package fuzzydrive_sim, which is not available ("
        + "; ".join(errors)
        + "); install fuzzydrive with its simulator (`make setup`), or start `fuzzydrive sim "
        "--link /tmp/fdsim` and use --port /tmp/fdsim"
    )


def is_hardware(url: str) -> bool:
    """Whether ``url`` looks like a USB serial device (an Uno resets when it is opened)."""
    return bool(re.match(r"^(/dev/(tty(ACM|USB)|cu\.|serial/)|COM\d)", url))


def is_bare_pty(url: str) -> bool:
    """Whether ``url`` names a pseudo-terminal by its number (``/dev/pts/3``), not by a link."""
    return bool(re.match(r"^/dev/pts/\d+$", url))


def open_port(url: str | None, timeout: float = 0.05, log: TextIO | None = None) -> Any:
    """Open a port by pyserial URL (``/dev/ttyACM0``, a pty, ``sim://...``, ``socket://``...).

    Parameters
    ----------
    url : str or None
        pyserial URL; None: the first Arduino found (see `choose_port`).
    timeout : float
        Read timeout [s].
    log : TextIO, optional
        Where the port choice is said (stderr).

    Returns
    -------
    serial.SerialBase
        The open port, 115200 baud 8N1.

    Raises
    ------
    PortError
        No port, an unknown scheme, the device cannot be opened, or another program has it
        open (a device is locked while open, so that two readers do not split its bytes).
    """
    target = choose_port(url, log)
    if target.startswith(("sim://", "simavr://")):
        ensure_sim_scheme()
    # A device path (not a URL) is locked while open (pyserial: flock): two processes reading
    # one tty each get part of the bytes, and both see torn frames and a "lost" port.
    exclusive = os.name == "posix" and "://" not in target
    extra = {"exclusive": True} if exclusive else {}
    try:
        return serial.serial_for_url(
            target, baudrate=BAUD, timeout=timeout, write_timeout=2.0, **extra
        )
    except (serial.SerialException, OSError, ValueError) as exc:
        if exclusive and getattr(exc, "errno", None) in (errno.EAGAIN, errno.EWOULDBLOCK):
            raise PortError(
                f"cannot open {target}: it is in use by another program (another fuzzydrive "
                "tool, a serial monitor, the Arduino IDE?); close that one first"
            ) from exc
        raise PortError(f"cannot open {target}: {exc}") from exc

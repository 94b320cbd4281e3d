"""Shared helpers of the simulator tests: protocol frames and a pty server subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import serial

from fuzzydrive.protocol import DEFAULT as CODEC  # re-exported for the tests
from fuzzydrive.protocol import Message
from fuzzydrive.session import TrajectorySpec

ROOT = Path(__file__).resolve().parents[2]
__all__ = [
    "CODEC",
    "E",
    "PtyClient",
    "circle_commands",
    "decode",
    "frame",
    "line_commands",
    "named",
    "pty_server",
    "read_until",
    "sim_env",
]
E = CODEC.enums


def frame(name: str, seq: int = 0, **fields: int) -> bytes:
    """Wire bytes of one command."""
    return CODEC.encode_frame(name, seq, **fields)


def circle_commands(radius_mm: int = 500, speed_mm_s: int = 200) -> bytes:
    """ARM, SET_MODE hybrid, START_TRAJECTORY circle (endless, starting on the path)."""
    circle = TrajectorySpec("circle", speed_mm_s / 1000, radius_m=radius_mm / 1000, laps=0)
    return (
        frame("ARM", 1)
        + frame("SET_MODE", 2, controller=int(E["ControllerMode"]["HYBRID"]), inner=0)
        + frame("START_TRAJECTORY", 3, **circle.wire_fields())
    )


def line_commands(length_mm: int, speed_mm_s: int = 200) -> bytes:
    """ARM, START_TRAJECTORY line (starting on the path)."""
    line = TrajectorySpec("line", speed_mm_s / 1000, length_m=length_mm / 1000)
    return frame("ARM", 1) + frame("START_TRAJECTORY", 2, **line.wire_fields())


def decode(data: bytes) -> list[Message]:
    """Every valid message in ``data``."""
    return CODEC.decode_frames(data)


def named(msgs: list[Message], name: str) -> list[Message]:
    return [m for m in msgs if m.name == name]


class PtyClient(serial.Serial):
    """A pyserial port that keeps what arrived while it was opening.

    pyserial's ``open()`` ends by flushing the input queue. A pty server sees the client as
    soon as the device is opened and sends its HELLO (and at ``--speed max`` telemetry) at
    once, so on a loaded machine that flush discarded the first frames the tests check. (A
    host tool copes: it asks for a HELLO when none comes.) Otherwise the pyserial port as is,
    locked (``exclusive``) like the tools' ports.
    """

    _opening = False

    def __init__(self, port: str, timeout: float = 1.0) -> None:
        super().__init__(port, 115200, timeout=timeout, exclusive=True)

    def open(self) -> None:
        self._opening = True
        try:
            super().open()
        finally:
            self._opening = False

    def _reset_input_buffer(self) -> None:  # what open() calls (pyserial 3.5, posix)
        if not self._opening:
            super()._reset_input_buffer()


def sim_env() -> dict[str, str]:
    env = dict(os.environ)
    extra = [str(ROOT / "sim"), str(ROOT / "host")]
    env["PYTHONPATH"] = os.pathsep.join([*extra, env.get("PYTHONPATH", "")])
    return env


@contextmanager
def pty_server(*args: str) -> Iterator[tuple[subprocess.Popen[str], str]]:
    """``python -m fuzzydrive_sim.cli ARGS`` in a subprocess; yields (process, port path)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzydrive_sim.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=sim_env(),
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        if not port:
            err = proc.stderr.read() if proc.stderr else ""
            raise AssertionError(f"server printed no port: {err}")
        yield proc, port
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def read_until(port: object, n_telemetry: int, timeout_s: float = 10.0) -> bytes:
    """Read from a pyserial port until ``n_telemetry`` TELEMETRY frames were seen."""
    dec = CODEC.decoder()
    out = bytearray()
    count = 0
    deadline = time.monotonic() + timeout_s
    while count < n_telemetry and time.monotonic() < deadline:
        chunk = port.read(256)  # type: ignore[attr-defined]
        out += chunk
        count += sum(1 for m in dec.feed(chunk) if m.name == "TELEMETRY")
    return bytes(out)

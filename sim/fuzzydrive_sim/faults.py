"""A fault-injecting serial link: a pty in front of any port that drops and corrupts bytes.

Put it between a host tool and a robot (or the simulator) to see what a noisy radio link or a
loose cable does to the protocol::

    python -m fuzzydrive_sim.faults --port /tmp/robot --link /tmp/noisy --drop 0.01 --corrupt 0.01
    fuzzydrive run --port /tmp/noisy --trajectory line --length 1

Each byte, in each direction, is independently dropped with probability ``drop``, else
corrupted (one random bit flipped) with probability ``corrupt``; a seed makes the faults
repeatable. At 1 % + 1 % a 10-byte command frame is lost about one time in six, a 75-byte
telemetry frame more often than not.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import random
import select
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import serial

from fuzzydrive_sim.ptylink import RawPty

__all__ = ["FaultStats", "FaultyLink", "main"]


@dataclass
class FaultStats:
    """Bytes seen, dropped and corrupted in one direction."""

    bytes: int = 0
    dropped: int = 0
    corrupted: int = 0


class _Faults:
    def __init__(self, drop: float, corrupt: float, rng: random.Random) -> None:
        self.drop, self.corrupt, self.rng = drop, corrupt, rng
        self.stats = FaultStats()

    def apply(self, data: bytes) -> bytes:
        out = bytearray()
        for b in data:
            self.stats.bytes += 1
            r = self.rng.random()
            if r < self.drop:
                self.stats.dropped += 1
            elif r < self.drop + self.corrupt:
                self.stats.corrupted += 1
                out.append(b ^ (1 << self.rng.randrange(8)))
            else:
                out.append(b)
        return bytes(out)


class FaultyLink:
    """A pty whose bytes reach ``upstream`` (a pyserial URL or device) through injected faults.

    Parameters
    ----------
    upstream : str
        The robot side: a device, the simulator's pty, or any pyserial URL.
    link : Path, optional
        Also make this path a symlink to the pty (an old symlink is replaced, a file is not).
    drop, corrupt : float
        Per-byte probabilities, each direction, in [0, 1).
    seed : int
        Seed of the fault sequence (each direction draws from its own generator).

    Attributes
    ----------
    path : str
        The pty a host tool opens.
    to_robot, to_host : FaultStats
        What happened to the bytes each way.
    """

    def __init__(
        self,
        upstream: str,
        link: Path | None = None,
        *,
        drop: float = 0.01,
        corrupt: float = 0.01,
        seed: int = 0,
    ) -> None:
        for name, p in (("drop", drop), ("corrupt", corrupt)):
            if not 0.0 <= p < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {p}")
        if drop + corrupt >= 1.0:
            raise ValueError("drop + corrupt must be below 1")
        self._up: Any = serial.serial_for_url(upstream, timeout=0.02)
        try:
            self._pty = RawPty(link)
        except BaseException:
            self._up.close()
            raise
        self.master, self.path = self._pty.master, self._pty.path
        self._down = _Faults(drop, corrupt, random.Random(seed * 2 + 0))
        self._upf = _Faults(drop, corrupt, random.Random(seed * 2 + 1))
        self.to_robot = self._upf.stats
        self.to_host = self._down.stats
        self.overflow_bytes = 0  # robot bytes no host was reading (the pty was full)
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._robot_to_host, daemon=True),
            threading.Thread(target=self._host_to_robot, daemon=True),
        ]
        self.error: BaseException | None = None

    def start(self) -> FaultyLink:
        for t in self._threads:
            t.start()
        return self

    def __enter__(self) -> FaultyLink:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _robot_to_host(self) -> None:
        os.set_blocking(self.master, False)
        try:
            while not self._stop.is_set():
                data = self._up.read(max(1, self._up.in_waiting))
                if not data:
                    continue
                data = self._down.apply(data)
                while data and not self._stop.is_set():
                    try:
                        n = os.write(self.master, data)
                    except BlockingIOError:
                        self.overflow_bytes += len(data)  # nobody reads: as a UART, lost
                        break
                    data = data[n:]
        except (serial.SerialException, OSError) as exc:
            self.error = exc
            self._stop.set()

    def _host_to_robot(self) -> None:
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([self.master], [], [], 0.05)
                if not ready:
                    continue
                try:
                    data = os.read(self.master, 4096)
                except BlockingIOError:
                    continue
                data = self._upf.apply(data)
                if data:
                    self._up.write(data)
        except (serial.SerialException, OSError) as exc:
            self.error = exc
            self._stop.set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until forwarding stops (an error on either side); True if it has."""
        return self._stop.wait(timeout)

    def close(self) -> None:
        """Stop forwarding, close both sides and remove the symlink."""
        self._stop.set()
        for t in self._threads:
            if t.is_alive():
                t.join(timeout=2.0)
        with contextlib.suppress(serial.SerialException, OSError):
            self._up.close()
        self._pty.close()


def _probability(text: str) -> float:
    try:
        p = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 <= p < 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1): {text}")
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m fuzzydrive_sim.faults``: serve the faulty pty until Ctrl-C."""
    p = argparse.ArgumentParser(
        prog="python -m fuzzydrive_sim.faults",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--port", required=True, help="the robot side (device, pty or pyserial URL)")
    p.add_argument("--link", type=Path, help="also make this path a symlink to the faulty pty")
    p.add_argument("--drop", type=_probability, default=0.01, help="per-byte drop probability")
    p.add_argument(
        "--corrupt", type=_probability, default=0.01, help="per-byte bit-flip probability"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the faults (default 0)")
    args = p.parse_args(argv)
    try:
        proxy = FaultyLink(
            args.port, args.link, drop=args.drop, corrupt=args.corrupt, seed=args.seed
        )
    except (ValueError, serial.SerialException, OSError) as exc:
        print(f"fuzzydrive_sim.faults: error: {exc}", file=sys.stderr)
        return 2
    print(proxy.path, flush=True)
    with proxy, contextlib.suppress(KeyboardInterrupt):
        proxy.wait()
    print(
        f"to robot: {proxy.to_robot}; to host: {proxy.to_host}; overflow {proxy.overflow_bytes} B",
        file=sys.stderr,
    )
    if proxy.error is not None:
        print(f"fuzzydrive_sim.faults: error: {proxy.error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

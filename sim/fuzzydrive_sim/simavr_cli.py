"""``fuzzydrive simavr``: the firmware ELF in simavr, serving its UART on a pseudo-terminal.

By default the ELF drives the simulator's robot (processor in the loop: the plant of
``fuzzydrive sim`` reads the motor driver's pins and turns the wheels' encoders, the port
carries the simulator's ground truth), so any host tool connects to the printed port as to
``fuzzydrive sim``'s robot, with the real firmware as the controller. ``--bare`` runs the MCU
alone: its UART on the pty, no plant (the encoders stand still), in 1 ms slices paced to real
time (``--speed``).

With ``--bootloader`` the board is an Uno as it leaves the factory: Optiboot in the boot
section, the reset vector there, and the application flash erased (or holding ``--elf``), the
MCU alone as with ``--bare``. It starts in the loader as after pressing reset, held until the
first byte arrives (a pty has no DTR line to reset it), so ``fuzzydrive flash --port PTY``
writes and verifies the firmware with avrdude; then the loader starts the new image, which
sends HELLO.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import select
import sys
import time
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import cannot_write_text, positive
from fuzzydrive_sim.cli import add_robot_options
from fuzzydrive_sim.pacing import parse_speed
from fuzzydrive_sim.pil import build_pil_robot
from fuzzydrive_sim.ptylink import RawPty
from fuzzydrive_sim.robotfile import RobotFileError
from fuzzydrive_sim.server import PtyServer, serve_forever
from fuzzydrive_sim.simavr import SimAVR, SimAVRError

__all__ = ["PtyBridge", "add_parser", "run"]

SLICE_MS = 1.0
DEFAULT_ELF = "build/firmware/firmware.elf"
DEFAULT_BOOTLOADER = "build/bootloader/optiboot_atmega328.hex"


class PtyBridge:
    """A pseudo-terminal wired to a :class:`SimAVR`'s UART.

    Parameters
    ----------
    sim : SimAVR
        The simulator; :meth:`step` advances it.
    link : Path, optional
        Also make this path a symlink to the pty (an old symlink is replaced, a file is not).
    """

    def __init__(self, sim: SimAVR, link: Path | None = None) -> None:
        self.sim = sim
        self._pty = RawPty(link, blocking=False)
        self.master, self.path = self._pty.master, self._pty.path
        self.dropped_bytes = 0  # output lost because nobody read the pty

    def step(self, ms: float = SLICE_MS) -> None:
        """Move host bytes in, run ``ms`` of simulated time, move firmware bytes out."""
        with contextlib.suppress(BlockingIOError, OSError):
            while data := os.read(self.master, 4096):
                self.sim.uart_write(data)
        self.sim.run_ms(ms)
        out = self.sim.uart_read()
        while out:
            try:
                n = os.write(self.master, out)
            except (BlockingIOError, OSError):
                self.dropped_bytes += len(out)
                break
            out = out[n:]

    def close(self) -> None:
        """Close the pty (and remove the symlink)."""
        self._pty.close()


def run(
    elf: Path | None,
    link: Path | None = None,
    speed: float = 1.0,
    duration_s: float | None = None,
    announce: bool = True,
    *,
    bootloader: Path | None = None,
) -> int:
    """Serve the bare MCU until Ctrl-C (or ``duration_s`` of simulated time); the exit code.

    With ``bootloader``, the CPU is held in reset until the host sends its first byte.
    """
    sim = SimAVR(elf, bootloader=bootloader)
    bridge = PtyBridge(sim, link)
    if announce:
        print(bridge.path, flush=True)
        if link is not None:
            print(f"{link} -> {bridge.path}", file=sys.stderr, flush=True)
    try:
        if bootloader is not None:
            # As if the programmer's DTR pulse had reset the board: the loader's 1 s window
            # opens when the host starts talking, not when this process started.
            select.select([bridge.master], [], [])
        start = time.monotonic()
        while duration_s is None or sim.time_s < duration_s:
            bridge.step()
            if speed > 0:
                ahead = sim.time_s / speed - (time.monotonic() - start)
                if ahead > 0:
                    time.sleep(ahead)
    except KeyboardInterrupt:
        pass
    finally:
        bridge.close()
        sim.close()
    return 0


def _speed(text: str) -> float:
    if text.strip() == "0":  # as fast as possible (the bare mode's former spelling)
        return math.inf
    try:
        return parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _cmd(args: argparse.Namespace) -> int:
    if args.bare or args.bootloader:
        boot = Path(args.bootloader) if args.bootloader else None
        elf = Path(args.elf) if args.elf else (None if boot else Path(DEFAULT_ELF))
        try:
            speed = 0.0 if math.isinf(args.speed) else args.speed
            return run(elf, args.link, speed, args.duration, bootloader=boot)
        except OSError as exc:  # the --link symlink
            print(f"fuzzydrive simavr: error: {cannot_write_text(args.link, exc)}", file=sys.stderr)
            return 2
        except SimAVRError as exc:
            print(f"fuzzydrive simavr: error: {exc}", file=sys.stderr)
            return 2
    if args.duration is not None:
        print("fuzzydrive simavr: error: --duration is for --bare only", file=sys.stderr)
        return 2
    try:
        robot = build_pil_robot(
            elf=args.elf or DEFAULT_ELF,
            robot=args.robot,
            disturbance=args.disturbance,
            seed=args.seed,
            overrides=args.set,
            pose_feedback=args.pose_feedback,
        )
    except (RobotFileError, SimAVRError) as exc:
        print(f"fuzzydrive simavr: error: {exc}", file=sys.stderr)
        return 2
    try:
        server = PtyServer(robot, speed=args.speed, link=args.link)
    except OSError as exc:
        robot.close()
        print(f"fuzzydrive simavr: error: {cannot_write_text(args.link, exc)}", file=sys.stderr)
        return 2
    try:
        return serve_forever(server, prog="fuzzydrive simavr")
    finally:
        robot.close()


def add_parser(subparsers: Any) -> None:
    """Add the ``simavr`` subcommand (sets ``func`` to a function returning the exit code)."""
    p = subparsers.add_parser(
        "simavr",
        help="run the firmware ELF in simavr, driving the simulated robot, on a pty",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--elf",
        default=None,
        help=f"firmware ELF (default: {DEFAULT_ELF}, `make firmware-elf`; with --bootloader, "
        "none: the application flash is erased)",
    )
    p.add_argument(
        "--bootloader",
        metavar="HEX",
        nargs="?",
        const=DEFAULT_BOOTLOADER,
        help="the bare MCU starting in this bootloader, to be flashed by `fuzzydrive flash` "
        f"(alone: {DEFAULT_BOOTLOADER}, `make bootloader`)",
    )
    p.add_argument("--link", type=Path, metavar="PATH", help="also make PATH a symlink to the pty")
    add_robot_options(p)
    p.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        metavar="1|max|X",
        help="1 = real time (default); max = as fast as the reader consumes (--bare: as fast "
        "as possible); X = X times real time",
    )
    p.add_argument(
        "--bare",
        action="store_true",
        help="the MCU alone: no plant, no ground truth, the encoders stand still",
    )
    p.add_argument(
        "--duration",
        type=positive,
        metavar="S",
        help="--bare: stop after S simulated seconds (default: until Ctrl-C)",
    )
    p.set_defaults(func=_cmd)

"""`fuzzydrive flash`: write the built firmware to an Uno with avrdude."""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from fuzzydrive.client import PortError, choose_port
from fuzzydrive.cliutil import formatter
from fuzzydrive.errors import CliError

DEFAULT_HEX = Path("build/firmware/firmware.hex")

EPILOG = """\
examples:
  fuzzydrive flash                                   # the first Arduino found
  fuzzydrive flash --port /dev/ttyACM0 --hex build/firmware/firmware.hex
  fuzzydrive flash --dry-run                         # print the avrdude command
  fuzzydrive simavr --bootloader --link /tmp/uno &   # a simulated Uno waiting in Optiboot
  fuzzydrive flash --port /tmp/uno                   # ... flashed through it, as a real one

Runs: avrdude -p atmega328p -c arduino -P PORT -b 115200 -D -U flash:w:HEX:i
(Uno with Optiboot; old Duemilanove/Nano bootloaders need --baud 57600).
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "flash",
        help="flash the built firmware (avrdude)",
        description="Flash the firmware hex to an Arduino Uno through its bootloader.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    p.add_argument(
        "--port",
        "-p",
        default=None,
        metavar="DEVICE",
        help="serial device of the board, e.g. /dev/ttyACM0 (not sim:// or a pty); default: "
        "the first USB Arduino (Uno, CH340, FTDI, CP210x) found, named on stderr",
    )
    p.add_argument(
        "--hex",
        type=Path,
        default=DEFAULT_HEX,
        metavar="FILE.hex",
        help=f"Intel-hex image (default {DEFAULT_HEX}, built by `make firmware-elf`)",
    )
    p.add_argument(
        "--baud", type=int, default=115200, help="bootloader baud rate (default 115200: Optiboot)"
    )
    p.add_argument("--avrdude", default="avrdude", help="avrdude executable (default: on PATH)")
    p.add_argument("--dry-run", action="store_true", help="print the command, do not run it")
    p.set_defaults(func=main)


def command(avrdude: str, port: str, hex_path: Path, baud: int) -> list[str]:
    return [
        avrdude,
        "-p",
        "atmega328p",
        "-c",
        "arduino",
        "-P",
        port,
        "-b",
        str(baud),
        "-D",
        "-U",
        f"flash:w:{hex_path}:i",
    ]


def main(args: argparse.Namespace) -> int:
    if not args.hex.is_file():
        raise CliError(f"{args.hex} not found: run `make firmware-elf` first (or give --hex)")
    exe = shutil.which(args.avrdude)
    if exe is None and not args.dry_run:
        raise CliError(
            f"{args.avrdude} not found: install it (Debian/Ubuntu: `sudo apt-get install "
            "avrdude`; macOS: `brew install avrdude`), or flash with PlatformIO: "
            "`pio run -e uno -t upload`"
        )
    if args.port and args.port.startswith(("sim://", "loop://", "socket://")):
        raise CliError(f"{args.port} is not a board: flash needs a serial device")
    try:
        port = choose_port(args.port, sys.stderr)
    except PortError as exc:
        if not args.dry_run:
            raise CliError(str(exc)) from None
        # A dry run is for reading the command before a board is plugged in.
        port = "PORT"
        print("fuzzydrive: no board found; PORT stands for its serial device", file=sys.stderr)
    cmd = command(exe or args.avrdude, port, args.hex, args.baud)
    print("fuzzydrive: " + " ".join(cmd), file=sys.stderr)
    if args.dry_run:
        return 0
    proc = subprocess.run(cmd, check=False)
    if proc.returncode != 0:
        raise CliError(f"avrdude failed (exit {proc.returncode}); see its output above")
    print("fuzzydrive: flashed; `fuzzydrive info` to check it", file=sys.stderr)
    return 0

"""Pieces every subcommand shares: argparse types, --port and --json, connecting, JSON."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import (  # the leaf module of the number types
    cannot_write_text,
    finite,
    int_at_least,
    non_negative,
    positive,
    positive_int,
)
from fuzzydrive.client import Connection, LinkError, PortError
from fuzzydrive.errors import CliError
from fuzzydrive.protocol import bits_names, enum_name

__all__ = [
    "PORT_HELP",
    "add_json",
    "add_port",
    "bits_names",
    "cannot_write",
    "connected",
    "enum_name",
    "finite",
    "formatter",
    "int_at_least",
    "non_negative",
    "positive",
    "positive_int",
    "print_json",
]

PORT_HELP = (
    "pyserial URL of the robot: a device (/dev/ttyACM0, COM3), the simulator's pty or --link "
    "path from `fuzzydrive sim`, sim://?seed=3&speed=max (in-process simulator), socket://host:"
    "port, loop://. Default: the first USB Arduino (Uno, CH340, FTDI, CP210x) found, named on "
    "stderr"
)


def add_port(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", "-p", metavar="URL", default=None, help=PORT_HELP)
    p.add_argument(
        "--hello-timeout",
        type=positive,
        default=5.0,
        metavar="S",
        help="give up when no HELLO arrives within S seconds (default 5; an Uno needs ~2 s to "
        "boot after the port opens)",
    )


def add_json(p: argparse.ArgumentParser, what: str = "the result") -> None:
    p.add_argument(
        "--json",
        action="store_true",
        help=f"print {what} as one JSON object on the last line of stdout",
    )


def formatter() -> type[argparse.RawDescriptionHelpFormatter]:
    return argparse.RawDescriptionHelpFormatter


@contextlib.contextmanager
def connected(args: argparse.Namespace) -> Iterator[Connection]:
    """A `Connection` for ``args.port``; every link error becomes a `CliError`."""
    conn = Connection(args.port, hello_timeout=getattr(args, "hello_timeout", 5.0), log=sys.stderr)
    try:
        conn.open()
        yield conn
    except (LinkError, PortError) as exc:
        raise CliError(str(exc)) from None
    finally:
        conn.close()


def cannot_write(path: str | Path, exc: OSError) -> CliError:
    """The error for an output file that cannot be created or written."""
    return CliError(cannot_write_text(path, exc))


def print_json(obj: Any) -> None:
    print(json.dumps(obj, sort_keys=True, default=str))

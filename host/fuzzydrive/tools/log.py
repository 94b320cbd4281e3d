"""`fuzzydrive log`: telemetry to CSV, surviving a port that vanishes and returns."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from fuzzydrive.client import SchemaMismatch
from fuzzydrive.cliutil import (
    add_json,
    add_port,
    cannot_write,
    connected,
    formatter,
    positive,
    print_json,
)
from fuzzydrive.errors import CliError
from fuzzydrive.session import LogWriteError, Recorder, print_summary, record

EPILOG = """\
examples:
  fuzzydrive log --port /dev/ttyACM0 -o run.csv              # until Ctrl-C
  fuzzydrive log --port 'sim://?seed=3&speed=max' -o run.csv --duration 20
  fuzzydrive log --port /tmp/fdsim -o run.csv --duration 60 --json

The CSV (docs/host-tools.md): a header row naming every column (units as name suffixes), "# key:
value" metadata lines (including "# units:"), one row per TELEMETRY frame, "# gap:" rows where
the port vanished or the robot restarted, and a final "# end: {...}" line with the counters.
Read it with fuzzydrive.session.read_log, numpy.genfromtxt(..., names=True, comments="#")
or pandas.read_csv(..., comment="#").
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "log",
        help="record telemetry to a CSV file",
        description="Record every TELEMETRY frame (and the simulator's ground truth) to CSV, "
        "flushing each row. Lost frames, CRC errors and reconnects are counted and reported; a "
        "port that vanishes is reopened when it returns, and the gap is written to the file.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    add_port(p)
    p.add_argument(
        "-o",
        "--output",
        required=True,
        type=Path,
        metavar="FILE.csv",
        help="CSV file to write (replaced)",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        metavar="S",
        help="stop after S seconds of robot time (telemetry clock; outages count); "
        "default: until Ctrl-C",
    )
    p.add_argument(
        "--no-reconnect",
        action="store_true",
        help="stop (exit 2) when the port vanishes instead of waiting for it",
    )
    p.add_argument(
        "--stall-timeout",
        type=positive,
        default=5.0,
        metavar="S",
        help="stop with an error when no telemetry arrives for S seconds (default 5)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    add_json(p, "the counters")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    with connected(args) as conn:
        rec = Recorder(
            conn,
            args.output,
            reconnect=not args.no_reconnect,
            progress=None if args.quiet else sys.stderr,
        )
        try:
            rec.start()
        except OSError as exc:
            raise cannot_write(args.output, exc) from None
        err: str | None = None
        try:
            err = record(conn, rec, args.duration, args.stall_timeout)
        except KeyboardInterrupt:
            print("\nfuzzydrive: interrupted", file=sys.stderr)
        except SchemaMismatch as exc:
            err = str(exc)
        except LogWriteError as exc:  # disk full, size limit: the rows flushed so far stay
            err = str(cannot_write(args.output, exc))
        finally:
            summary = rec.finish()
        print_summary(summary)
        if args.json:
            print_json(summary)
        if err:
            raise CliError(err)
    return 0

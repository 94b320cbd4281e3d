"""`fuzzydrive log`: telemetry to CSV, surviving a port that vanishes and returns."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import positive
from fuzzydrive.cli import CliError
from fuzzydrive.client import Connection, PortLost, SchemaMismatch
from fuzzydrive.tools._common import (
    add_json,
    add_port,
    cannot_write,
    connected,
    formatter,
    print_json,
)
from fuzzydrive.tools.logfile import LogWriteError
from fuzzydrive.tools.recorder import Recorder, print_summary

EPILOG = """\
examples:
  fuzzydrive log --port /dev/ttyACM0 -o run.csv              # until Ctrl-C
  fuzzydrive log --port 'sim://?seed=3&speed=max' -o run.csv --duration 20
  fuzzydrive log --port /tmp/fdsim -o run.csv --duration 60 --json

The CSV (docs/host-tools.md): a header row naming every column (units as name suffixes), "# key:
value" metadata lines (including "# units:"), one row per TELEMETRY frame, "# gap:" rows where
the port vanished or the robot restarted, and a final "# end: {...}" line with the counters.
Read it with fuzzydrive.tools.logfile.read_log, numpy.genfromtxt(..., names=True, comments="#")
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


def record(
    conn: Connection,
    rec: Recorder,
    duration: float | None,
    stall_timeout: float,
    stop: Any = None,
    *,
    port_return_s: float | None = None,
    keepalive_s: float | None = None,
) -> str | None:
    """Pump ``rec`` until ``duration`` (robot time) or ``stop(rec)`` is true.

    A vanished port is waited for until ``duration`` is used up, and at most ``port_return_s``
    (None: no limit). With ``keepalive_s``, a STATUS_REQUEST goes out every that many seconds
    of robot time (the telemetry's clock, which lost frames do not slow), so that a robot
    driving for this host does not take it for lost (host_timeout). Returns an error text (stall
    or a port that never came back), else None.
    """
    last_rows, last_change = -1, time.monotonic()
    reconnects = conn.stats.reconnects
    kept_at = 0.0
    try:
        while duration is None or rec.elapsed_s < duration:
            if keepalive_s and rec.elapsed_s - kept_at >= keepalive_s and conn.port:
                kept_at = rec.elapsed_s
                conn.send("STATUS_REQUEST")
            give_up = None
            if duration is not None:
                give_up = time.monotonic() + max(0.0, duration - rec.elapsed_s)
            if port_return_s is not None:
                limit = time.monotonic() + port_return_s
                give_up = limit if give_up is None else min(give_up, limit)
            rec.pump(0.05, give_up_at=give_up)
            if stop is not None and stop(rec):
                break
            now = time.monotonic()
            # The stall clock restarts with every row and every reconnect (an outage is timed
            # by the reconnect logic, not taken for a stalled stream once the port is back).
            if rec.telemetry_rows != last_rows or conn.stats.reconnects != reconnects:
                last_rows, last_change = rec.telemetry_rows, now
                reconnects = conn.stats.reconnects
            elif now - last_change > stall_timeout and conn.port is not None:
                return f"no telemetry for {stall_timeout:.1f} s (telemetry_divider = 0?)"
    except PortLost as exc:
        return str(exc)
    return None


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

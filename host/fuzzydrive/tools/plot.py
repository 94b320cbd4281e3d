"""`fuzzydrive plot`: the paper's Figure 9 panels from a telemetry log."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import cannot_write_text
from fuzzydrive.cliutil import formatter, positive_int
from fuzzydrive.errors import CliError
from fuzzydrive.session.logfile import read_log
from fuzzydrive.session.logplot import plot_log

EPILOG = """\
examples:
  fuzzydrive plot run.csv -o fig.png
  fuzzydrive plot run.csv -o fig.pdf --title "hybrid, 1 m circle"

Panels: (a) trajectory against the reference (x-y, equal aspect; ground truth where the log has
it), (b) tracking error over time, (c) scheduled Kp Ki Kd, (d) fuzzy scale factors dKp dKi dKd.
Reconnections (# gap rows) are marked with dotted vertical lines.
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="plot a log: trajectory, error, scheduled gains, scale factors (paper's Fig. 9)",
        description="Draw the paper's Figure 9 panels from a CSV written by `fuzzydrive log` "
        "or `fuzzydrive run`.",
        epilog=EPILOG,
        formatter_class=formatter(),
    )
    p.add_argument("log", type=Path, metavar="RUN.csv", help="telemetry log")
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        metavar="FIG.png",
        help="image to write (format from the extension: png, pdf, svg)",
    )
    p.add_argument("--title", default=None, help="figure title (default: the file name)")
    p.add_argument(
        "--dpi", type=positive_int, default=120, help="resolution of raster output (120)"
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    try:
        cols, meta = read_log(args.log)
        fig = plot_log(cols, meta, args.title if args.title is not None else args.log.name)
    except (OSError, ValueError, KeyError) as exc:
        raise CliError(f"cannot plot {args.log}: {exc}") from None
    try:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.output, dpi=args.dpi)
    except (OSError, ValueError) as exc:  # ValueError: an image format matplotlib lacks
        raise CliError(cannot_write_text(args.output, exc)) from None
    print(f"fuzzydrive: wrote {args.output}")
    return 0

"""Host tools run against a robot or the simulator: info, log, monitor, param, run, plot, flash,
and the bring-up ones: disarm/estop, jog, check, calibrate, identify.

Each module has ``add_parser(subparsers)``; `SUBCOMMANDS` lists them for the ``fuzzydrive``
command line (`fuzzydrive.cli`), `add_all` registers them on any parser.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fuzzydrive.tools import (
    calibrate,
    check,
    flash,
    identify,
    info,
    jog,
    log,
    monitor,
    param,
    plot,
    run,
    stop,
)

SUBCOMMANDS: tuple[Callable[[Any], None], ...] = (
    info.add_parser,
    log.add_parser,
    monitor.add_parser,
    param.add_parser,
    run.add_parser,
    plot.add_parser,
    flash.add_parser,
    stop.add_parser,
    jog.add_parser,
    check.add_parser,
    calibrate.add_parser,
    identify.add_parser,
)
TOOLS = (
    "info",
    "log",
    "monitor",
    "param",
    "run",
    "plot",
    "flash",
    "stop",
    "jog",
    "check",
    "calibrate",
    "identify",
)


def add_all(subparsers: Any) -> None:
    """Add every host-tool subcommand to ``subparsers`` (from ``add_subparsers()``)."""
    for add_parser in SUBCOMMANDS:
        add_parser(subparsers)

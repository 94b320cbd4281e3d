"""Host tools run against a robot or the simulator: info, log, monitor, param, run, plot, flash.

Each module has ``add_parser(subparsers)``; `add_all` registers them all on the ``fuzzydrive``
command line.
"""

from __future__ import annotations

from typing import Any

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
    import importlib

    for name in TOOLS:
        importlib.import_module(f"fuzzydrive.tools.{name}").add_parser(subparsers)

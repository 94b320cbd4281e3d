"""The `fuzzydrive` command line: one parser, a subcommand per tool, registered from one table."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

from fuzzydrive import __version__
from fuzzydrive import demo as demo_cli
from fuzzydrive.compiler import cli as compile_cli
from fuzzydrive.errors import CliError, Terminated, atomic, signals_handled
from fuzzydrive.experiment import cli as experiment_cli
from fuzzydrive.fuzzy import cli as fis_cli
from fuzzydrive.protocol import cli as protocol_cli
from fuzzydrive.tools import SUBCOMMANDS as TOOL_SUBCOMMANDS
from fuzzydrive.ui import cli as ui_cli
from fuzzydrive_sim.commands import SUBCOMMANDS as SIM_SUBCOMMANDS

__all__ = ["SUBCOMMANDS", "CliError", "Terminated", "atomic", "build_parser", "entry", "main"]

#: Every subcommand, in the order of ``--help``: ``add_parser(subparsers)`` of its module, which
#: adds the subparser and sets its ``func(args) -> int``. A new subcommand is one line here.
SUBCOMMANDS: tuple[Callable[[Any], None], ...] = (
    fis_cli.add_parser,
    compile_cli.add_parser,
    protocol_cli.add_parser,
    *TOOL_SUBCOMMANDS,
    ui_cli.add_parser,
    *SIM_SUBCOMMANDS,
    experiment_cli.add_parser,
    demo_cli.add_parser,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzydrive",
        description="Hybrid Fuzzy-PID controller for differential-drive robots: fuzzy engine, "
        "rule compiler, firmware tools and simulator.",
    )
    parser.add_argument("--version", action="version", version=f"fuzzydrive {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add_parser in SUBCOMMANDS:
        add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with signals_handled():
            result: int = args.func(args)
    except CliError as exc:
        print(f"fuzzydrive: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`fuzzydrive param list | head`): not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Terminated:
        print("fuzzydrive: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("fuzzydrive: interrupted", file=sys.stderr)
        return 130
    return result


def entry() -> None:
    sys.exit(main())

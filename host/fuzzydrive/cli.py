"""The `fuzzydrive` command line: one parser, a subcommand per tool."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from types import FrameType
from typing import ClassVar

from fuzzydrive import __version__


class CliError(Exception):
    """An error the user can act on: printed to stderr without a traceback, exit code 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (``timeout``, a harness, systemd), raised where Ctrl-C would be.

    A KeyboardInterrupt, so that every tool's Ctrl-C path runs: ``run`` disarms the robot,
    ``log`` writes its end line, the simulators remove their links. A second SIGTERM kills.
    """


_MAIN_PID = {"pid": -1}


class _Deferral:
    depth = 0
    pending: ClassVar[list[tuple[Callable[[int, FrameType | None], object], int]]] = []


def _deferrable(
    handler: Callable[[int, FrameType | None], object],
) -> Callable[[int, FrameType | None], None]:
    """``handler``, postponed to the end of an `atomic` section when one is running."""

    def on_signal(signum: int, frame: FrameType | None) -> None:
        if _Deferral.depth:
            _Deferral.pending.append((handler, signum))
            return
        handler(signum, frame)

    return on_signal


@contextlib.contextmanager
def atomic() -> Iterator[None]:
    """Run a few statements that must not be split by Ctrl-C or SIGTERM (a log row and its
    count, a held row and its release): the signal's KeyboardInterrupt / `Terminated` is raised
    when the section ends. Only while `main` runs (its handlers); a no-op elsewhere."""
    _Deferral.depth += 1
    try:
        yield
    finally:
        _Deferral.depth -= 1
        if not _Deferral.depth and _Deferral.pending:
            handler, signum = _Deferral.pending[0]
            _Deferral.pending.clear()
            handler(signum, None)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if os.getpid() != _MAIN_PID["pid"]:  # a forked worker (experiment --jobs): die as usual
        os.kill(os.getpid(), signal.SIGTERM)
        return
    raise Terminated()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzydrive",
        description="Hybrid Fuzzy-PID controller for differential-drive robots: fuzzy engine, "
        "rule compiler, firmware tools and simulator.",
    )
    parser.add_argument("--version", action="version", version=f"fuzzydrive {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    from fuzzydrive.compiler.cli import add_parser as add_compile
    from fuzzydrive.demo import add_parser as add_demo
    from fuzzydrive.experiment.cli import add_parser as add_experiment
    from fuzzydrive.fuzzy.cli import add_parser as add_fis
    from fuzzydrive.protocol.cli import add_parser as add_protocol
    from fuzzydrive.tools import add_all as add_tools
    from fuzzydrive.ui import add_parser as add_ui
    from fuzzydrive_sim.cli import add_parser as add_sim
    from fuzzydrive_sim.compare import add_parser as add_compare
    from fuzzydrive_sim.simavr_cli import add_parser as add_simavr

    add_fis(sub)
    add_compile(sub)
    add_protocol(sub)
    add_tools(sub)
    add_ui(sub)
    add_sim(sub)
    add_simavr(sub)
    add_compare(sub)
    add_experiment(sub)
    add_demo(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    _MAIN_PID["pid"] = os.getpid()
    old = old_int = None
    if main_thread:
        old = signal.signal(signal.SIGTERM, _deferrable(_on_sigterm))
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            old_int = signal.signal(signal.SIGINT, _deferrable(signal.default_int_handler))
    try:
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
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, old)
            if old_int is not None:
                signal.signal(signal.SIGINT, old_int)
    return result


def entry() -> None:
    sys.exit(main())

"""Errors a user acts on; how Ctrl-C and SIGTERM reach the tools (a leaf: imports none of ours)."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import ClassVar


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
    when the section ends. Only while `signals_handled` is active; a no-op elsewhere."""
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


@contextlib.contextmanager
def signals_handled() -> Iterator[None]:
    """SIGTERM raises `Terminated`, and both it and Ctrl-C wait for the end of an `atomic`
    section, while the block runs (in the main thread; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _MAIN_PID["pid"] = os.getpid()
    old = signal.signal(signal.SIGTERM, _deferrable(_on_sigterm))
    old_int = None
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        old_int = signal.signal(signal.SIGINT, _deferrable(signal.default_int_handler))
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)

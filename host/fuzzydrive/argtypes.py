"""Pieces every CLI command shares and that depend on nothing else of the package: argparse
number types, and one wording for an output path that cannot be written."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "cannot_write_text",
    "ensure_dir",
    "finite",
    "int_at_least",
    "non_negative",
    "positive",
    "positive_int",
]


def _number(test: Callable[[float], bool], what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(x) and test(x)):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {what}")
        return x

    return parse


#: argparse types: a finite float, > 0 or >= 0 (NaN, inf and the wrong sign refused).
finite = _number(lambda x: True, "a finite number")
positive = _number(lambda x: x > 0, "a number > 0")
non_negative = _number(lambda x: x >= 0, "a number >= 0")


def int_at_least(lo: int) -> Callable[[str], int]:
    """argparse type: an integer >= ``lo``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = lo - 1  # not an integer: the same message
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}")
        return v

    return parse


#: argparse type: an integer >= 1.
positive_int = int_at_least(1)


def cannot_write_text(path: str | Path, exc: OSError | ValueError) -> str:
    """``cannot write PATH: WHY`` for an error raised while creating or writing ``path``.

    A parent that exists but is not a directory is named as such (``mkdir`` says only "File
    exists" and ``open`` "Not a directory"); otherwise the OS's reason, or the exception's text
    (a ValueError: an image format matplotlib cannot write).
    """
    for parent in Path(path).parents:
        if parent.exists():
            if not parent.is_dir():
                return f"cannot write {path}: {parent} is not a directory"
            break
    why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return f"cannot write {path}: {why}"


def ensure_dir(path: str | Path) -> str | None:
    """Create directory ``path`` (and its parents) before any work is done for it.

    Returns None, or the one-line error (`cannot_write_text`) when it cannot be created, so a
    command that would write there fails at once instead of after its runs.
    """
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return cannot_write_text(path, exc)
    return None

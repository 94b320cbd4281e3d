"""The simulator's subcommands of the ``fuzzydrive`` command line: ``sim``, ``simavr`` and
``compare``.

Each entry is an ``add_parser(subparsers)`` function, as in `fuzzydrive.cli.SUBCOMMANDS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fuzzydrive_sim import cli, compare, simavr_cli

SUBCOMMANDS: tuple[Callable[[Any], None], ...] = (
    cli.add_parser,
    simavr_cli.add_parser,
    compare.add_parser,
)

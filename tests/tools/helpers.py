"""Helpers of the host-tool tests: the tools' parser without cli.py, the simulator marker."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence

import pytest

from fuzzydrive.errors import CliError
from fuzzydrive.tools import add_all


def run_cli(argv: Sequence[str]) -> int:
    """Like ``fuzzydrive.cli.main`` with only the host tools: CliError -> stderr, exit 2."""
    parser = argparse.ArgumentParser(prog="fuzzydrive")
    sub = parser.add_subparsers(dest="command", required=True)
    add_all(sub)
    args = parser.parse_args(list(argv))
    try:
        return int(args.func(args))
    except CliError as exc:
        print(f"fuzzydrive: error: {exc}", file=sys.stderr)
        return 2


def sim_available() -> bool:
    return importlib.util.find_spec("fuzzydrive_sim") is not None


needs_sim = pytest.mark.skipif(not sim_available(), reason="simulator (fuzzydrive_sim) absent")

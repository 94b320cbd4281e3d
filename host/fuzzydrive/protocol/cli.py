"""The `fuzzydrive protocol` subcommand: regenerate or check protocol.h and the protocol doc."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fuzzydrive.protocol import cppgen, docgen


def _header(args: argparse.Namespace) -> int:
    argv = ["-o", str(args.output)] + (["--check"] if args.check else [])
    return cppgen.main(argv)


def _docs(args: argparse.Namespace) -> int:
    return docgen.main([str(args.path)] + (["--check"] if args.check else []))


def add_parser(subparsers: Any) -> None:
    """Register ``protocol header -o PATH [--check]`` and ``protocol docs [PATH] [--check]``.

    ``subparsers`` is the object returned by ``ArgumentParser.add_subparsers()``; each leaf
    sets ``func`` to a function of the Namespace returning the exit code.
    """
    p = subparsers.add_parser(
        "protocol",
        help="serial protocol: generate the C++ header and doc tables",
        description="Generate firmware/generated/protocol.h and the tables of docs/protocol.md "
        "from host/fuzzydrive/protocol/messages.toml; --check exits 1 when a file is stale.",
    )
    sub = p.add_subparsers(dest="protocol_command", metavar="ACTION", required=True)
    h = sub.add_parser("header", help="write (or --check) the C++ header")
    h.add_argument("-o", "--output", type=Path, default=Path(cppgen.HEADER_REPO_PATH))
    h.add_argument("--check", action="store_true", help="exit 1 if the file differs")
    h.set_defaults(func=_header)
    d = sub.add_parser("docs", help="update (or --check) the tables in docs/protocol.md")
    d.add_argument("path", type=Path, nargs="?", default=Path(docgen.DOC_REPO_PATH))
    d.add_argument("--check", action="store_true", help="exit 1 if the tables are stale")
    d.set_defaults(func=_docs)

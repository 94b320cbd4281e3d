"""`fuzzydrive compile`: a 1- or 2-input rule base to the firmware's C++ table header."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import cannot_write_text
from fuzzydrive.compiler.header import render_header
from fuzzydrive.compiler.table import (
    DEFAULT_EVAL_GRID,
    DEFAULT_FORMAT,
    DEFAULT_GRID,
    FORMATS,
    CompileError,
    compile_table,
    measure_error,
)
from fuzzydrive.errors import CliError
from fuzzydrive.fuzzy import DEFAULT_POINTS, FisError, parse_fis


def project_root(start: Path) -> Path | None:
    """The nearest ancestor of `start` holding pyproject.toml or .git (paths are shown from it)."""
    for d in [start, *start.parents]:
        if (d / "pyproject.toml").is_file() or (d / ".git").exists():
            return d
    return None


def display_path(path: Path, root: Path | None) -> str:
    """`path` relative to `root` when inside it (stable whatever the working directory; a
    symlinked path is shown as given, e.g. the checkout's rules/ for the packaged rules)."""
    p = Path(os.path.abspath(path))
    if root is not None:
        try:
            return p.relative_to(root).as_posix()
        except ValueError:
            pass
    return p.as_posix()


def _cmd_compile(args: argparse.Namespace) -> int:
    src = Path(args.fis)
    out = Path(args.output)
    try:
        raw = src.read_bytes()
    except OSError as exc:
        raise CliError(f"{src}: {exc.strerror or exc}") from None
    try:
        fis = parse_fis(raw.decode("utf-8-sig"), str(src))
    except UnicodeDecodeError:
        raise CliError(f"{src}: not a text file") from None
    except FisError as exc:
        raise CliError(str(exc)) from None
    name = args.name or out.stem
    t0 = time.perf_counter()
    try:
        table = compile_table(fis, args.grid, args.format, args.points)
        t_table = time.perf_counter() - t0
        report = measure_error(table, args.eval_grid)
    except CompileError as exc:
        raise CliError(f"{src}: {exc}") from None
    t_total = time.perf_counter() - t0
    root = project_root(out.resolve().parent)
    src_disp = display_path(src, root)
    out_disp = display_path(out, root)
    cmd = f"fuzzydrive compile {src_disp} --grid {args.grid} --format {args.format}"
    if args.points != DEFAULT_POINTS:
        cmd += f" --points {args.points}"
    if args.name:
        cmd += f" --name {args.name}"
    cmd += f" -o {out_disp}"
    try:
        text = render_header(table, name, src_disp, hashlib.sha256(raw).hexdigest(), cmd)
    except CompileError as exc:
        raise CliError(f"{src}: {exc}") from None

    status = "written"
    code = 0
    if args.check:
        try:
            current = out.read_text(encoding="utf-8")
        except OSError:
            current = None
        if current == text:
            status = "up to date"
        else:
            status = "missing" if current is None else "out of date"
            code = 1
    else:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise CliError(cannot_write_text(out_disp, exc)) from None

    summary: dict[str, Any] = {
        "source": src_disp,
        "output": out_disp,
        "status": status,
        "grid": list(table.grid),
        "format": table.fmt,
        "points": table.points,
        "eval_grid": args.eval_grid,
        "bytes": table.nbytes,
        "table_hash32": f"0x{table.table_hash32:08x}",
        "seconds_table": round(t_table, 4),
        "seconds_total": round(t_total, 4),
        "outputs": [
            {
                "name": r.name,
                "frac_bits": r.frac_bits,
                "max_error": r.max_error,
                "rms_error": r.rms_error,
                "max_error_pct_of_range": 100.0 * r.max_error / r.range_span,
                "worst_at": list(r.worst_at),
            }
            for r in report
        ],
    }
    if not args.quiet:
        dims = "x".join(str(n) for n in table.grid)
        print(
            f"{src_disp}: {dims} {table.fmt} table, {table.nbytes} bytes, "
            f"hash 0x{table.table_hash32:08x}"
        )
        dense = "x".join([str(args.eval_grid)] * len(table.grid))
        print(f"interpolation error against the exact engine on a {dense} grid:")
        print(f"  {'output':<10} {'Q':>3} {'max':>10} {'rms':>10} {'max % range':>12}  worst at")
        for r in report:
            at = ", ".join(f"{v:g}" for v in r.worst_at)
            print(
                f"  {r.name:<10} {r.frac_bits:>3} {r.max_error:>10.5f} {r.rms_error:>10.5f} "
                f"{100 * r.max_error / r.range_span:>11.2f}%  ({at})"
            )
        print(f"{out_disp}: {status} ({t_total:.2f} s)")
    if code:
        print(f"fuzzydrive: {out_disp} is {status}; regenerate with:\n  {cmd}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    return code


def add_parser(subparsers: Any) -> None:
    """Register `compile`."""
    p = subparsers.add_parser(
        "compile",
        help="compile a rule base into the firmware's C++ lookup-table header",
        description="Sample a 1- or 2-input rule base on a uniform grid, quantise it to fixed "
        "point and write a C++14 header with PROGMEM tables. Reports the interpolation error "
        "against the exact engine. Example: fuzzydrive compile rules/paper_gains.fis --grid 17 "
        "-o firmware/generated/gain_table.h",
    )
    p.add_argument("fis", metavar="FIS", help="the .fis rule base")
    p.add_argument("-o", "--output", required=True, metavar="HEADER", help="the header to write")
    p.add_argument(
        "--grid",
        type=int,
        default=DEFAULT_GRID,
        help=f"nodes per input axis (default {DEFAULT_GRID})",
    )
    p.add_argument(
        "--format",
        choices=sorted(FORMATS),
        default=DEFAULT_FORMAT,
        help=f"stored value type (default {DEFAULT_FORMAT})",
    )
    p.add_argument(
        "--points",
        type=int,
        default=DEFAULT_POINTS,
        help="output samples for Mamdani defuzzification (default 101)",
    )
    p.add_argument("--name", help="C++ namespace inside fd:: (default: the header's file stem)")
    p.add_argument(
        "--eval-grid",
        type=int,
        default=DEFAULT_EVAL_GRID,
        help=f"points per input of the dense error grid (default {DEFAULT_EVAL_GRID})",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="do not write; exit 1 when the header on disk differs from a fresh build",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.add_argument("-q", "--quiet", action="store_true", help="no report")
    p.set_defaults(func=_cmd_compile)

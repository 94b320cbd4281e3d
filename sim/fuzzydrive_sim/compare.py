"""``fuzzydrive compare LOG_A LOG_B``: are two telemetry logs the same run, row for row?

For whoever changes the firmware or the simulator: a SIL log (``sim://``) and a PIL log
(``simavr://``) of the same scenario, seed and parameters must agree in every column except the
host's clock and the measured execution times; two SIL logs of one seed in every column. The
command prints the first differing row and column (and how many rows and columns differ) and
exits 0 when the logs agree, 1 when they differ, 2 when a file is not a log.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fuzzydrive.session.logfile import read_log

#: Columns that differ between runs of the same robot by nature: the host's wall clock and the
#: execution times the AVR measures (the host-built core reports 0).
DEFAULT_IGNORE = ("host_time_s", "exec_us", "exec_max_us")


@dataclass
class Comparison:
    """Outcome of `compare_logs`."""

    rows_a: int
    rows_b: int
    columns: list[str]  #: compared
    ignored: list[str]
    only_a: list[str] = field(default_factory=list)  #: columns in A only (not compared)
    only_b: list[str] = field(default_factory=list)
    first: dict[str, Any] | None = None  #: first difference: row (1-based), t_ms, column, a, b
    differing_rows: int = 0
    differing_columns: dict[str, int] = field(default_factory=dict)  #: column -> rows

    @property
    def identical(self) -> bool:
        return self.first is None and self.rows_a == self.rows_b

    def as_dict(self) -> dict[str, Any]:
        return {
            "identical": self.identical,
            "rows_a": self.rows_a,
            "rows_b": self.rows_b,
            "columns": len(self.columns),
            "ignored": self.ignored,
            "only_a": self.only_a,
            "only_b": self.only_b,
            "first": self.first,
            "differing_rows": self.differing_rows,
            "differing_columns": self.differing_columns,
        }


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def compare_logs(
    path_a: str | Path, path_b: str | Path, ignore: tuple[str, ...] | list[str] = DEFAULT_IGNORE
) -> Comparison:
    """Compare two logs row by row over their common columns (but ``ignore``).

    Raises
    ------
    ValueError
        A file is not a fuzzydrive log. OSError: it cannot be read.
    """
    cols_a, meta_a = read_log(path_a)
    cols_b, meta_b = read_log(path_b)
    ign = [c for c in meta_a.columns if c in ignore]
    common = [c for c in meta_a.columns if c in cols_b and c not in ignore]
    res = Comparison(
        rows_a=len(cols_a[meta_a.columns[0]]),
        rows_b=len(cols_b[meta_b.columns[0]]),
        columns=common,
        ignored=ign,
        only_a=[c for c in meta_a.columns if c not in cols_b],
        only_b=[c for c in meta_b.columns if c not in cols_a],
    )
    n = min(res.rows_a, res.rows_b)
    ta = cols_a.get("t_ms")
    for i in range(n):
        bad = [c for c in common if not _same(float(cols_a[c][i]), float(cols_b[c][i]))]
        if not bad:
            continue
        res.differing_rows += 1
        for c in bad:
            res.differing_columns[c] = res.differing_columns.get(c, 0) + 1
        if res.first is None:
            c = bad[0]
            res.first = {
                "row": i + 1,
                "t_ms": None if ta is None else _num(float(ta[i])),
                "column": c,
                "a": _num(float(cols_a[c][i])),
                "b": _num(float(cols_b[c][i])),
            }
    return res


def _num(v: float) -> float | int | None:
    if math.isnan(v):
        return None
    return int(v) if v.is_integer() else v


def report(res: Comparison, a: str, b: str) -> str:
    """The human-readable result (several lines)."""
    lines = []
    if res.only_a or res.only_b:
        lines.append(
            "not compared (in one log only): "
            + ", ".join([f"{c} ({a})" for c in res.only_a] + [f"{c} ({b})" for c in res.only_b])
        )
    if res.first is not None:
        f = res.first
        at = f" (t_ms {f['t_ms']})" if f["t_ms"] is not None else ""
        lines.append(
            f"first difference: row {f['row']}{at}, column {f['column']}: {f['a']} in {a}, "
            f"{f['b']} in {b}"
        )
        cols = sorted(res.differing_columns.items(), key=lambda kv: -kv[1])
        lines.append(
            f"{res.differing_rows} of {min(res.rows_a, res.rows_b)} rows differ, in "
            + ", ".join(f"{c} ({k})" for c, k in cols)
        )
    if res.rows_a != res.rows_b:
        lines.append(f"row counts differ: {res.rows_a} in {a}, {res.rows_b} in {b}")
    if res.identical:
        lines.append(
            f"identical: {res.rows_a} rows, {len(res.columns)} columns"
            + (f" (ignored: {', '.join(res.ignored)})" if res.ignored else "")
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """The ``compare`` command; exit status 0 identical, 1 different, 2 bad input."""
    ignore = list(DEFAULT_IGNORE) if not args.all_columns else []
    ignore += args.ignore
    try:
        res = compare_logs(args.log_a, args.log_b, ignore)
    except (OSError, ValueError) as exc:
        print(f"fuzzydrive compare: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res.as_dict()))
    else:
        print(report(res, args.log_a, args.log_b))
    return 0 if res.identical else 1


def add_parser(subparsers: Any) -> None:
    """Register ``compare`` (sets ``func``)."""
    p = subparsers.add_parser(
        "compare",
        help="compare two telemetry logs row by row (e.g. SIL against PIL)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log_a", metavar="LOG_A", help="a log of fuzzydrive run / log")
    p.add_argument("log_b", metavar="LOG_B", help="the other log")
    p.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="COLUMN",
        help=f"also ignore COLUMN (repeatable; ignored by default: {', '.join(DEFAULT_IGNORE)})",
    )
    p.add_argument(
        "--all-columns",
        action="store_true",
        help=f"compare {', '.join(DEFAULT_IGNORE)} too",
    )
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)

"""`fuzzydrive fis eval|show|plot`: evaluate, summarise and draw a .fis rule base."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import cannot_write_text, finite
from fuzzydrive.errors import CliError
from fuzzydrive.fuzzy.engine import DEFAULT_POINTS, Engine
from fuzzydrive.fuzzy.fisfile import read_fis
from fuzzydrive.fuzzy.model import FIS, FisError
from fuzzydrive.fuzzy.plot import plot_fis
from fuzzydrive.resources import rules_file

# Negative numbers, including exponent forms such as -1e-3, are values, not options.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def fis_path(name: str) -> Path:
    """``name`` as a path; else the packaged rule base of that name (``paper_gains[.fis]``)."""
    given = Path(name)
    if given.exists() or given.parent != Path():
        return given
    packaged = rules_file(name if name.endswith(".fis") else name + ".fis")
    return packaged if packaged.is_file() else given


def _load(path: str) -> FIS:
    try:
        return read_fis(fis_path(path))
    except FisError as exc:
        raise CliError(str(exc)) from None


def _cmd_eval(args: argparse.Namespace) -> int:
    fis = _load(args.file)
    if len(args.inputs) != len(fis.inputs):
        names = " ".join(v.name for v in fis.inputs)
        raise CliError(
            f"{args.file} has {len(fis.inputs)} inputs ({names}); got {len(args.inputs)} values"
        )
    if args.points < 2:
        raise CliError("--points must be at least 2")
    values = Engine(fis, points=args.points)(args.inputs)
    for var, x in zip(fis.inputs, args.inputs, strict=True):
        lo, hi = var.range
        note = "" if lo <= x <= hi else f"  (outside [{lo:g}, {hi:g}]: clipped to the range)"
        print(f"input  {var.name} = {x:g}{note}")
    for var, y in zip(fis.outputs, values, strict=True):
        print(f"output {var.name} = {y:.6g}")
    if args.json:
        print(json.dumps([float(v) for v in values]))
    return 0


def rule_grid(fis: FIS, output: int) -> list[list[str]]:
    """The rule table of a 2-input FIS for one output: rows input 0 terms, columns input 1."""
    a, b = fis.inputs[0], fis.inputs[1]
    grid = [["." for _ in b.mfs] for _ in a.mfs]
    var = fis.outputs[output]
    for rule in fis.rules:
        i, j = rule.antecedent
        c = rule.consequent[output]
        if i > 0 and j > 0 and c != 0 and rule.connection == 1:
            label = var.mfs[abs(c) - 1].name
            grid[i - 1][j - 1] = ("not " if c < 0 else "") + label
    return grid


def _rule_text(fis: FIS, k: int) -> str:
    rule = fis.rules[k]
    conn = " and " if rule.connection == 1 else " or "
    parts = []
    for idx, var in zip(rule.antecedent, fis.inputs, strict=True):
        if idx:
            neg = "not " if idx < 0 else ""
            parts.append(f"{var.name} is {neg}{var.mfs[abs(idx) - 1].name}")
    cons = []
    for idx, var in zip(rule.consequent, fis.outputs, strict=True):
        if idx:
            neg = "not " if idx < 0 else ""
            cons.append(f"{var.name} is {neg}{var.mfs[abs(idx) - 1].name}")
    cond = conn.join(parts) or ("always" if rule.connection == 1 else "never")
    return f"{k + 1:3d}. if {cond} then {', '.join(cons)} ({rule.weight:g})"


def _simple_grid(fis: FIS) -> bool:
    """True when every rule is a plain AND of one term of each of two inputs."""
    return len(fis.inputs) == 2 and all(
        r.connection == 1 and all(i > 0 for i in r.antecedent) for r in fis.rules
    )


def _cmd_show(args: argparse.Namespace) -> int:
    fis = _load(args.file)
    print(
        f"{fis.name}: {fis.type}, {len(fis.inputs)} inputs, {len(fis.outputs)} outputs, "
        f"{len(fis.rules)} rules"
    )
    if fis.is_sugeno:
        print(f"  and={fis.and_method} or={fis.or_method} defuzz={fis.defuzz_method}")
    else:
        print(
            f"  and={fis.and_method} or={fis.or_method} imp={fis.imp_method} "
            f"agg={fis.agg_method} defuzz={fis.defuzz_method}"
        )
    for role, variables in (("input", fis.inputs), ("output", fis.outputs)):
        for var in variables:
            print(f"{role} {var.name} [{var.range[0]:g}, {var.range[1]:g}]")
            for mf in var.mfs:
                params = " ".join(f"{p:g}" for p in mf.params)
                print(f"    {mf.name:<12} {mf.kind}[{params}]")
    if _simple_grid(fis):
        a, b = fis.inputs
        for o, var in enumerate(fis.outputs):
            grid = rule_grid(fis, o)
            width = max([4, *(len(m.name) for m in b.mfs), *(len(c) for r in grid for c in r)])
            head = max([len(a.name) + len(b.name) + 3, *(len(m.name) for m in a.mfs)])
            print(f"\nrules for {var.name} (rows: {a.name}, columns: {b.name})")
            corner = f"{a.name} \\ {b.name}"
            print(f"{corner:<{head}} " + " ".join(f"{m.name:>{width}}" for m in b.mfs))
            for mf, row in zip(a.mfs, grid, strict=True):
                print(f"{mf.name:<{head}} " + " ".join(f"{c:>{width}}" for c in row))
    else:
        print("\nrules")
        for k in range(len(fis.rules)):
            print(_rule_text(fis, k))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    fis = _load(args.file)
    if args.points < 2:
        raise CliError("--points must be at least 2")
    units: dict[str, str] = {}
    names = {v.name for v in (*fis.inputs, *fis.outputs)}
    for item in args.unit:
        name, sep, text = item.partition("=")
        if not sep or name not in names:
            raise CliError(
                f"--unit {item!r}: expected NAME=UNIT with NAME one of {', '.join(sorted(names))}"
            )
        units[name] = text
    try:
        plot_fis(fis, args.output, points=args.points, units=units)
    except (OSError, ValueError) as exc:  # ValueError: an image format matplotlib lacks
        raise CliError(cannot_write_text(args.output, exc)) from None
    print(f"wrote {args.output}")
    return 0


def add_parser(subparsers: Any) -> None:
    """Register `fis` and its subcommands."""
    fis = subparsers.add_parser(
        "fis",
        help="evaluate, show or plot a MATLAB .fis rule base",
        description="Work with MATLAB .fis rule bases (Mamdani and Sugeno).",
    )
    sub = fis.add_subparsers(dest="fis_command", metavar="ACTION", required=True)
    ev = sub.add_parser(
        "eval",
        help="evaluate the outputs for one input vector",
        description="Evaluate a rule base like MATLAB's evalfis. Inputs outside a variable's "
        "range are clipped to it. Example: fuzzydrive fis eval rules/paper_gains.fis -0.5 0.3",
    )
    ev._negative_number_matcher = _NEGATIVE_NUMBER  # values like -1e-3 are inputs
    ev.add_argument(
        "--points",
        type=int,
        default=DEFAULT_POINTS,
        help="output sample points for Mamdani defuzzification (default 101, MATLAB's)",
    )
    ev.add_argument(
        "--json", action="store_true", help="also print the outputs as a JSON list on the last line"
    )
    ev.add_argument(
        "file",
        metavar="FILE",
        help="the .fis file, or a packaged rule base by name (paper_gains, paper_motor)",
    )
    ev.add_argument("inputs", metavar="X", type=finite, nargs="+", help="one value per input")
    ev.set_defaults(func=_cmd_eval)
    sh = sub.add_parser(
        "show",
        help="print a summary and each output's rule table",
        description="Print variables, terms and each output's rule table as a grid. "
        "Example: fuzzydrive fis show rules/paper_gains.fis",
    )
    sh.add_argument("file", metavar="FILE", help="the .fis file, or a packaged rule base by name")
    sh.set_defaults(func=_cmd_show)
    pl = sub.add_parser(
        "plot",
        help="draw membership functions and control surfaces",
        description="Draw the membership functions and each output's control surface. "
        "Example: fuzzydrive fis plot rules/paper_motor.fis -o motor.png --unit rpm=RPM "
        "--unit voltage=V",
    )
    pl.add_argument("file", metavar="FILE", help="the .fis file, or a packaged rule base by name")
    pl.add_argument("-o", "--output", required=True, metavar="OUT.png")
    pl.add_argument("--points", type=int, default=DEFAULT_POINTS)
    pl.add_argument(
        "--unit",
        action="append",
        default=[],
        metavar="NAME=UNIT",
        help="unit of a variable's axis (a .fis file has none), e.g. rpm=RPM (repeatable)",
    )
    pl.set_defaults(func=_cmd_plot)

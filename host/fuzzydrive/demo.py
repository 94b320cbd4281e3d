"""`fuzzydrive demo`: what `make demo` runs.

First the paper's rule bases through the engine and the rule compiler (Table 5 reproduced,
Table 1 compiled into the firmware's lookup table with its error figures, plots), then a short
version of the paper's comparison (Table 6) in the simulator, with tuned baselines.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import ensure_dir
from fuzzydrive.compiler import compile_table, measure_error
from fuzzydrive.errors import CliError
from fuzzydrive.experiment.demo import run_demo
from fuzzydrive.experiment.runner import RunSpec, run_one
from fuzzydrive.experiment.scenarios import make_scenarios
from fuzzydrive.fuzzy import Engine, read_fis
from fuzzydrive.fuzzy.plot import plot_fis
from fuzzydrive.resources import rules_file

PAPER_TABLE5 = ((100.0, 2.73), (200.0, 2.47), (350.0, 0.817))
"""The paper's Table 5: RPM input and the printed voltage output."""


def _cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if why := ensure_dir(out):
        raise CliError(why)

    motor = read_fis(rules_file("paper_motor.fis"))
    engine = Engine(motor)
    print("Experiment 1, motor-speed FLC (Table 3), 101-point centroid, inputs clipped to range")
    print(f"  {'RPM':>6} {'fuzzydrive [V]':>15} {'paper [V]':>10}")
    for rpm, paper in PAPER_TABLE5:
        print(f"  {rpm:>6g} {engine([rpm])[0]:>15.4f} {paper:>10g}")
    print(
        "  (the paper's 2.47 at 200 RPM is the bisector of the finely sampled set: "
        "docs/rule-bases.md)"
    )

    gains = read_fis(rules_file("paper_gains.fis"))
    print("\nExperiment 2 gain scheduler (Table 1): 49 rules, outputs dKp dKi dKd")
    print(f"  {'grid':>5} {'format':>6} {'bytes':>6}   max / rms error per output")
    for n in (9,) if args.quick else (9, 17, 33):
        for fmt in ("int16",) if args.quick else ("int16", "int8"):
            table = compile_table(gains, n, fmt)
            rep = measure_error(table)
            errs = "  ".join(f"{r.name} {r.max_error:.3f}/{r.rms_error:.4f}" for r in rep)
            print(f"  {n:>5} {fmt:>6} {table.nbytes:>6}   {errs}")
    g = Engine(gains)
    print("\n  sample scheduled factors (e, de) -> dKp dKi dKd")
    for e, de in ((0.0, 0.0), (-1.0, -1.0), (1.0, 1.0), (0.5, -0.2), (-0.5, 0.3)):
        vals = " ".join(f"{v:.4f}" for v in g([e, de]))
        print(f"  ({e:+.1f}, {de:+.1f}) -> {vals}")

    plot_fis(gains, out / "paper_gains.png")
    plot_fis(motor, out / "paper_motor.png")
    print(f"\nwrote {out / 'paper_gains.png'} and {out / 'paper_motor.png'}")
    if args.no_experiment:
        return 0
    if args.quick:
        return _quick_run(out)

    print("\nExperiment 2 in the simulator (short version of `fuzzydrive experiment`)\n")
    return run_demo(out / "experiment", jobs=args.jobs)


def _quick_run(out: Path) -> int:
    """One simulated run of the hybrid controller on the 2 m line (a few seconds)."""
    (line,) = make_scenarios("line")
    spec = RunSpec(line, "hybrid", 1, "nominal", out / "quick_line_hybrid.csv")
    print(f"\nOne simulator run: hybrid controller, {line.describe()}")
    res = run_one(spec)
    if not res.ok:
        print(f"fuzzydrive: the run failed: {res.outcome} {res.error or ''}".rstrip())
        return 1
    avg = res.metrics.get("odo_avg_error_cm")
    print(f"  {res.outcome}: average tracking error {avg:.2f} cm (odometry); log {spec.log_path}")
    return 0


def add_parser(subparsers: Any) -> None:
    """Register `demo`."""
    p = subparsers.add_parser(
        "demo",
        help="run the showcase (what `make demo` runs)",
        description="Run the paper's rule bases through the engine and the rule compiler, "
        "print the figures and write plots. Example: fuzzydrive demo --out out/demo",
    )
    p.add_argument("--out", default="out/demo", help="folder for the figures (default out/demo)")
    p.add_argument("--jobs", type=int, default=None, help="parallel runs (default: CPU count)")
    p.add_argument(
        "--no-experiment", action="store_true", help="only the rule-base part (no simulator)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a few seconds: the rule bases, one table size, the plots and one simulator run",
    )
    p.set_defaults(func=_cmd_demo)

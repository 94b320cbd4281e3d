"""`fuzzydrive experiment` and `fuzzydrive tune` (register both with `add_parser`)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from fuzzydrive.argtypes import ensure_dir, positive_int
from fuzzydrive.client.params import ParamError, read_param_file
from fuzzydrive.cliutil import connected, formatter
from fuzzydrive.errors import CliError
from fuzzydrive.experiment.aggregate import Aggregate, aggregate
from fuzzydrive.experiment.core import TRACTION_ON, Plan, merged_config
from fuzzydrive.experiment.pose import (
    POSE_SEEDS,
    POSE_SET,
    PoseCell,
    pose_cells,
    pose_section,
    pose_specs,
    pose_table,
)
from fuzzydrive.experiment.report import json_clean, table_rows, text_table, write_report
from fuzzydrive.experiment.runner import (
    CONTROLLERS,
    DASK_ADDRESS_HELP,
    DEFAULT_ELF,
    DISTURBANCES,
    ENGINES,
    ClusterError,
    RunSpec,
    check_dask_address,
    dask_cluster,
    print_failures,
    run_many,
)
from fuzzydrive.experiment.scenarios import (
    SCENARIO_NAMES,
    SCENARIO_SETS,
    SPEED_RANGE_M_S,
    Scenario,
    make_scenarios,
)
from fuzzydrive.experiment.tune import (
    DEFAULT_BUDGET,
    DEFAULT_TUNING_DISTURBANCE,
    DEFAULT_TUNING_SEEDS,
    TUNED,
    TUNING_SCENARIOS,
    constraint_params,
    parse_seeds,
    tune_all,
    tuning_seeds_of,
)
from fuzzydrive_sim.robotfile import RobotFileError

EXPERIMENT_EPILOG = """\
examples:
  fuzzydrive experiment --seeds 10 --jobs 2                      # simulator, the paper's paths
  fuzzydrive experiment --scenario all --seeds 30 --params params/ --jobs 2 --out out/report
                                          # every scenario set: paper, envelope, varied robots
  fuzzydrive experiment --scenario circle --disturbance nominal,all --seeds 30 --json
  fuzzydrive experiment --params params/ --out out/exp            # tuned_<controller>.toml files
  fuzzydrive experiment --params pid=a.toml,hybrid=b.toml --seeds 5
  fuzzydrive experiment --engine avr --seeds 5 --jobs 2           # the firmware ELF in simavr
  fuzzydrive experiment --seeds 30 --dask tcp://sched:8786        # runs on a Dask cluster
  fuzzydrive experiment --port /dev/ttyACM0 --seeds 3 --params params/   # a real robot

Scenario sets (--scenario): paper (circle and line; circle or line alone), envelope (speeds,
start offsets and headings; at most 6 seeds, disturbance all), varied (the paper's paths on a
robot drawn per seed, disturbance all), all (every set). The paper's paths start 0.22 m to the
left of the path (the path's origin 22 cm to the robot's right), as the paper's error does.
Every controller runs under the same accel_max / omega_rate_max, derived from the robot file's
tyre friction (traction_limits). On a real robot (--port) the runs are one at a time and you
are asked to put the robot back at its start before each (--yes: don't ask).
"""

TUNE_EPILOG = """\
examples:
  fuzzydrive tune --budget 200 --jobs 2 -o params/                # regenerates params/
  fuzzydrive tune --controllers pid,hybrid --budget 60 --jobs 2 -o /tmp/tuned
  fuzzydrive tune --dask local:2 -o params/                       # the same on local Dask workers
  fuzzydrive tune --robot myrobot.toml -o params/myrobot/          # a robot from `identify`
  fuzzydrive tune --tuning-seeds 2000-2007 --scenario circle --speed 0.3 -o /tmp/tuned

By default the tuning scenarios T1-T4 (both paths at 0.1-0.4 m/s, 0-0.75 m and 0-90° off the
path: docs/experiments.md), seeds 1000-1001, disturbance all; at most --budget cost
evaluations per controller, the same for every controller: differential evolution (seeded) for
half of them, then Nelder-Mead within the bounds from the best point for the rest.

Writes params/tuned_<controller>.toml (load with `fuzzydrive param apply` or
`fuzzydrive experiment --params params/`) and tune_summary.{json,md}. The tuning seeds must not
overlap the experiment's evaluation seeds (1..N).
"""


def _list(text: str, allowed: tuple[str, ...], what: str, all_is_every: bool = True) -> list[str]:
    items: list[str] = []
    for x in text.split(","):
        x = x.strip()
        if not x:
            continue
        if x == "all" and all_is_every:
            items.extend(a for a in allowed if a not in items)
            continue
        if x not in allowed:
            also = " (or all)" if all_is_every else ""
            raise CliError(f"unknown {what} {x!r}: one of {', '.join(allowed)}{also}")
        if x not in items:
            items.append(x)
    if not items:
        raise CliError(f"no {what} given")
    return items


def parse_disturbances(text: str) -> list[str]:
    """``--disturbance``: presets or a comma list; ``all`` is the preset, ``every`` all four."""
    if text.strip() == "every":
        return list(DISTURBANCES)
    try:
        return _list(text, DISTURBANCES, "disturbance", all_is_every=False)
    except CliError as exc:
        raise CliError(f"{exc} (or every)") from None


#: START_TRAJECTORY's offsets are int16 millimetres.
OFFSET_MAX_M = 32.767


def _offset(v: str) -> float:
    try:
        x = float(v)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and abs(x) <= OFFSET_MAX_M):
        raise argparse.ArgumentTypeError(
            f"must be a finite distance within ±{OFFSET_MAX_M} m (START_TRAJECTORY's "
            f"offset_y_mm), got {v!r}"
        )
    return x


def _band(v: str) -> float:
    try:
        x = float(v)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite distance > 0 [m], got {v!r}")
    return x


def _speed(v: str) -> float:
    s = float(v)
    lo, hi = SPEED_RANGE_M_S
    if not lo <= s <= hi:
        raise argparse.ArgumentTypeError(f"speed must be {lo}..{hi} m/s (the paper's range)")
    return s


def _param_files(spec: str | None, controllers: list[str]) -> dict[str, Path]:
    """--params: a folder of tuned_<c>.toml, one file for all, or c=file,c=file."""
    if not spec:
        return {}
    if "=" in spec:
        out: dict[str, Path] = {}
        for part in spec.split(","):
            c, _, f = part.partition("=")
            if c.strip() not in CONTROLLERS:
                raise CliError(f"--params: unknown controller {c!r}")
            out[c.strip()] = Path(f.strip())
        return out
    if Path(spec).is_dir():
        # a controller with nothing to tune (alg2: no outer loop) runs on its defaults
        tunable = [c for c in controllers if c in TUNED]
        for c in tunable:
            tf = Path(spec) / f"tuned_{c}.toml"
            if not tf.is_file():
                raise CliError(f"--params {spec}: no {tf.name} (run `fuzzydrive tune -o {spec}`)")
        return {c: Path(spec) / f"tuned_{c}.toml" for c in tunable}
    return dict.fromkeys(controllers, Path(spec))


def check_seeds_disjoint(files: dict[str, Path], seeds: list[int]) -> None:
    """Refuse evaluation seeds that a tuned file was tuned on (named in its banner)."""
    for f in dict.fromkeys(files.values()):
        common = sorted(set(tuning_seeds_of(f) or ()) & set(seeds))
        if common:
            shown = ", ".join(str(s) for s in common[:8]) + (", ..." if len(common) > 8 else "")
            raise CliError(
                f"{f}: its gains were tuned on seeds the evaluation uses ({shown}); the tuning "
                "seeds must be disjoint from the evaluation seeds 1..N (a tuned controller "
                "scored on its own tuning runs is flattered): use fewer --seeds or re-tune "
                "with other --tuning-seeds"
            )


def _params_for(spec: str | None, controllers: list[str]) -> dict[str, tuple[tuple[str, int], ...]]:
    """--params: a folder of tuned_<c>.toml, one file for all, or c=file,c=file."""
    out: dict[str, tuple[tuple[str, int], ...]] = {}
    try:
        for c, f in _param_files(spec, controllers).items():
            out[c] = tuple(read_param_file(f).items())
    except ParamError as exc:
        raise CliError(str(exc)) from None
    for c, p in out.items():
        out[c] = tuple((k, v) for k, v in p if k != "controller_mode")  # the run sets the mode
    return out


def _dask_address(v: str) -> str:
    try:
        return check_dask_address(v)
    except ClusterError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--dask {v}: ")) from None


def _add_dask(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--dask",
        type=_dask_address,
        default=None,
        metavar="ADDRESS",
        help=f"run on a Dask distributed cluster: {DASK_ADDRESS_HELP} (needs the dask extra; "
        "--jobs is then ignored)",
    )


@contextlib.contextmanager
def _executor_factory(
    address: str | None,
) -> Iterator[Callable[[int], Executor] | None]:
    """The --dask cluster's executor factory (None without --dask: processes of --jobs)."""
    if address is None:
        yield None
        return
    try:
        with dask_cluster(address) as factory:
            yield factory
    except ClusterError as exc:
        raise CliError(str(exc)) from None


def add_parser(subparsers: Any) -> None:
    """Register `experiment` and `tune`."""

    p = subparsers.add_parser(
        "experiment",
        help="the paper's comparison (Table 6): PID vs FLC vs hybrid over seeds, with statistics",
        description="Run each controller on the paper's paths over N seeds (simulator) or N "
        "repetitions (robot), score the logs, print mean ± std, paired differences (t CI, "
        "Wilcoxon) and the table beside the paper's Table 6.",
        epilog=EXPERIMENT_EPILOG,
        formatter_class=formatter(),
    )
    p.add_argument(
        "--scenario",
        default="paper",
        help="scenario sets: paper (= circle,line), circle, line, "
        + ", ".join(k for k in SCENARIO_SETS if k != "paper")
        + ", all (every set) or a comma list (paper)",
    )
    p.add_argument("--controllers", default="pid,flc,hybrid", help="comma list (pid,flc,hybrid)")
    p.add_argument(
        "--disturbance",
        default="nominal,all",
        help="simulator presets nominal, slip, odobias, all (the preset) or a comma list; "
        "'every' for all four (default nominal,all)",
    )
    p.add_argument("--seeds", type=int, default=10, metavar="N", help="seeds 1..N (10)")
    p.add_argument(
        "--speed", type=_speed, default=0.2, metavar="M/S", help="path speed 0.1-0.5 (0.2)"
    )
    p.add_argument(
        "--offset",
        type=_offset,
        default=0.22,
        metavar="M",
        help="start offset to the left of the path [m] (0.22, the paper's initial error)",
    )
    p.add_argument(
        "--params",
        default=None,
        metavar="FILE|DIR|c=FILE,...",
        help="parameter file(s): one for all, a folder of tuned_<controller>.toml, or "
        "pid=FILE,hybrid=FILE",
    )
    p.add_argument(
        "--compare-default",
        action="store_true",
        help="with --params: also run the default gains (paired tuned − default)",
    )
    p.add_argument("--band", type=_band, default=0.05, metavar="M", help="settling band [m]")
    p.add_argument("--port", default=None, help="a real robot's port (default: the simulator)")
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default="sil",
        help="simulator: sil = the firmware's core built for the host (default); avr = the "
        "firmware ELF in simavr driving the same plant (real execution times)",
    )
    p.add_argument(
        "--elf",
        default=DEFAULT_ELF,
        metavar="ELF",
        help="firmware ELF of --engine avr (default: %(default)s; `make firmware-elf harness`)",
    )
    p.add_argument("--robot", default=None, metavar="FILE.toml", help="simulator robot file")
    p.add_argument("--yes", action="store_true", help="robot: don't prompt between runs")
    p.add_argument(
        "--jobs", "-j", type=positive_int, default=1, metavar="J", help="parallel runs (1)"
    )
    _add_dask(p)
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="write report + figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--logs", type=Path, default=None, metavar="DIR", help="run logs (OUT/logs)")
    p.add_argument("--json", action="store_true", help="print one JSON object with every figure")
    p.set_defaults(func=main_experiment)

    t = subparsers.add_parser(
        "tune",
        help="tune each controller's parameters fairly (differential evolution then Nelder-Mead, "
        "same budget and limits)",
        description="Tune kp/ki/kd_base, kx_along, e_max and edot_max of each controller (flc: "
        "no ki_base) by differential evolution and then a bounded Nelder-Mead refinement from its "
        "best point, on tuning scenarios and seeds, under the same "
        "turn-rate smoothness limit, minimising a documented cost (docs/experiments.md); write "
        "tuned_<controller>.toml parameter files.",
        epilog=TUNE_EPILOG,
        formatter_class=formatter(),
    )
    t.add_argument(
        "--controllers",
        default=",".join(TUNED),
        help=f"comma list of {', '.join(TUNED)} (default: all of them; alg2 has no outer loop "
        "and runs on its defaults)",
    )
    t.add_argument(
        "--scenario",
        default="tuning",
        help="tuning (T1-T4, the default), or circle, line, all at --speed and --offset",
    )
    seeds = f"{DEFAULT_TUNING_SEEDS[0]}-{DEFAULT_TUNING_SEEDS[-1]}"
    t.add_argument(
        "--tuning-seeds",
        default=seeds,
        help=f"seeds, e.g. 1000-1003 or 1000,1005 (default {seeds})",
    )
    t.add_argument(
        "--disturbance",
        default=DEFAULT_TUNING_DISTURBANCE,
        choices=DISTURBANCES,
        help=f"simulator preset while tuning ({DEFAULT_TUNING_DISTURBANCE})",
    )
    t.add_argument(
        "--speed", type=_speed, default=0.2, metavar="M/S", help="with --scenario circle|line|all"
    )
    t.add_argument(
        "--offset", type=_offset, default=0.22, metavar="M", help="with --scenario circle|line|all"
    )
    t.add_argument(
        "--budget",
        type=int,
        default=DEFAULT_BUDGET,
        metavar="N",
        help=f"cost evaluations per controller ({DEFAULT_BUDGET})",
    )
    t.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    t.add_argument(
        "--robot",
        default=None,
        metavar="FILE.toml",
        help="simulator robot file (e.g. from `fuzzydrive identify`; default: the paper's robot)",
    )
    t.add_argument("--jobs", "-j", type=positive_int, default=1, metavar="J")
    _add_dask(t)
    t.add_argument("-o", "--output", type=Path, required=True, metavar="DIR")
    t.add_argument("--json", action="store_true", help="print the summary as JSON")
    t.set_defaults(func=main_tune)


def _command() -> str:
    return "fuzzydrive " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def print_tables(agg: Aggregate, out: Any = None) -> None:
    """Print every side-by-side table of ``agg`` and the conclusion (stdout)."""

    out = out or sys.stdout
    paper = agg.cells_of("paper")
    gains = sorted({c.key.gains for c in paper})
    dists = sorted({c.key.disturbance for c in paper})
    for g in gains:
        for d in dists:
            for src, what in (("odo", "vs odometry"), ("gt", "vs ground truth")):
                rows = table_rows(agg, g, d, src)
                if len(rows) <= 2:
                    continue
                print(
                    f"\n== {g} gains, disturbance {d}, {what} (mean ± std over seeds) ==", file=out
                )
                print(text_table(rows), file=out)
    ex = agg.exec_time
    if all(v.exec_us_mean is None for v in ex.values()):
        if ex:
            print(f"\nExecution time: {next(iter(ex.values())).note}", file=out)
    else:
        print(
            "\nExecution time of the tick (exec_us while the trajectory runs, mean / worst): "
            + ", ".join(
                f"{c} {v.exec_us_mean / 1000:.3f} / {(v.exec_us_worst or 0) / 1000:.3f} ms"
                for c, v in ex.items()
                if v.exec_us_mean is not None
            ),
            file=out,
        )
    print("\nConclusion:", file=out)
    for c in agg.conclusion:
        print(f"  - {c}", file=out)


def scenario_plans(
    text: str, speed_m_s: float, offset_m: float
) -> list[tuple[str, list[Scenario]]]:
    """``--scenario``: (set name, scenarios) per selected set, in `SCENARIO_SETS` order.

    ``circle`` and ``line`` select the paper's set with that path only; ``all`` every set.
    ``--speed`` and ``--offset`` apply to the paper's paths.
    """
    allowed = (*SCENARIO_SETS, POSE_SET, *SCENARIO_NAMES)
    items = _list(text, allowed, "scenario", all_is_every=False) if text.strip() != "all" else []
    if text.strip() == "all":
        items = list(SCENARIO_SETS)
    items = [n for n in items if n != POSE_SET]  # not a set of paths: `wants_pose`
    paths = [n for n in items if n in SCENARIO_NAMES]
    if "paper" in items:
        paths = list(SCENARIO_NAMES)
    out: list[tuple[str, list[Scenario]]] = []
    for name, sset in SCENARIO_SETS.items():
        if name == "paper":
            if paths:
                out.append((name, make_scenarios(paths, speed_m_s, offset_m)))
        elif name in items:
            out.append((name, sset.scenarios()))
    return out


def wants_pose(text: str) -> bool:
    """Whether ``--scenario`` selects the pose-feedback scenario (``pose``, or ``all``)."""
    names = {x.strip() for x in text.split(",")}
    return POSE_SET in names or "all" in names


def _constraints(robot: str | None) -> tuple[tuple[str, int], ...]:
    """The common smoothness limits of every controller: what the robot's tyres allow."""
    try:
        return tuple(constraint_params(robot).items())
    except RobotFileError as exc:
        raise CliError(f"--robot: {exc}") from None


def main_experiment(args: argparse.Namespace) -> int:
    """`fuzzydrive experiment`."""

    err = sys.stderr
    controllers = _list(args.controllers, CONTROLLERS, "controller")
    dists = parse_disturbances(args.disturbance)
    if args.seeds < 1:
        raise CliError("--seeds must be >= 1")
    try:
        selected = scenario_plans(args.scenario, args.speed, args.offset)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    pose = wants_pose(args.scenario)
    if args.port and (pose or any(name != "paper" for name, _ in selected)):
        raise CliError(
            "--port: only the paper's paths run on a real robot (the other scenario sets need "
            "the simulator's seeds and robot variations)"
        )
    if args.robot is not None and not Path(args.robot).is_file():
        raise CliError(f"--robot {args.robot}: no such file")
    if args.engine == "avr":
        if args.port:
            raise CliError("--engine avr is a simulator; a real robot (--port) is its own engine")
        if not Path(args.elf).is_file():
            raise CliError(f"--elf {args.elf}: no such ELF (run `make firmware-elf harness`)")
    tuned = _params_for(args.params, controllers)
    if not args.port:  # on a robot the "seeds" are repetitions, not simulator seeds
        check_seeds_disjoint(_param_files(args.params, controllers), list(range(1, args.seeds + 1)))
    gain_sets: dict[str, dict[str, tuple[tuple[str, int], ...]]] = {}
    if not tuned or args.compare_default:
        gain_sets["default"] = {}
    if tuned:
        gain_sets["tuned"] = tuned
    out_dir: Path | None = args.out
    log_dir = args.logs or (out_dir / "logs" if out_dir else Path("out/experiment/logs"))
    for d in (out_dir, log_dir):  # before the first run, not after the last
        if d is not None and (why := ensure_dir(d)):
            raise CliError(why)
    constraints = _constraints(args.robot)
    plans = []
    for name, scenarios in selected:
        sset = SCENARIO_SETS[name]
        seeds = list(range(1, args.seeds + 1))
        if sset.max_seeds is not None:
            seeds = seeds[: sset.max_seeds]
        plans.append(
            Plan(
                scenarios,
                controllers,
                list(sset.disturbances) if sset.disturbances else dists,
                seeds,
                log_dir,
                gain_sets,
                port=args.port,
                robot=args.robot,
                band_m=args.band,
                engine=args.engine,
                elf=args.elf if args.engine == "avr" else None,
                constraints=constraints,
                variation=sset.variation,
                scenario_set=name,
            )
        )
    before = None
    if args.port:
        # One HELLO first: a robot that is not there is one error, not a prompt and a failed
        # run for every planned run.

        with connected(argparse.Namespace(port=args.port)):
            pass
        if args.jobs > 1:
            print(
                "fuzzydrive: a real robot runs one trajectory at a time (--jobs ignored)", file=err
            )

        def before(spec: RunSpec) -> None:
            sc = spec.scenario
            msg = (
                f"next: {spec.controller} on the {sc.name} (repetition {spec.seed}, "
                f"{spec.gains} gains). Put the robot at its start pose, facing along the path "
                f"(the path starts {100 * sc.start_offset_m:.0f} cm to its right); "
                "press Enter to run, Ctrl-C to stop."
            )
            print(f"fuzzydrive: {msg}", file=err)
            if not args.yes:
                try:
                    input()
                except EOFError:
                    raise CliError(
                        "no answer on stdin (use --yes to run without prompts)"
                    ) from None

    if args.port and args.dask:
        raise CliError("--dask runs simulator runs; a real robot (--port) runs here, one at a time")
    t0 = time.monotonic()
    pose_runs = (
        pose_specs(
            list(range(1, min(args.seeds, POSE_SEEDS) + 1)),
            log_dir / POSE_SET,
            controllers=controllers,
            params=tuned,
            constraints=constraints,
            overrides=TRACTION_ON,
        )
        if pose
        else []
    )
    specs = [s for p in plans for s in p.specs()]
    n = len(specs) + len(pose_runs)
    where = f"Dask {args.dask}" if args.dask else f"{args.jobs} job(s)"
    with _executor_factory(args.dask) as factory:
        print(f"fuzzydrive: {n} runs, {where}; logs in {log_dir}", file=err)
        # one batch (one progress bar, one cluster session): the plans' runs, then the pose runs
        everything = run_many(
            specs + pose_runs,
            jobs=1 if args.port else args.jobs,
            executor_factory=factory,
            progress=None if args.quiet else err,
            before_each=before,
        )
    results, pose_results = everything[: len(specs)], everything[len(specs) :]
    print_failures(everything, err)
    agg = aggregate(results, merged_config(plans, _command()))
    cells: list[PoseCell] = []
    if pose_results:
        agg.failed_runs += sum(not r.ok for r in pose_results)
        agg.runs += len(pose_results)
        cells = pose_cells(pose_results)
    agg.wall_time_s = round(time.monotonic() - t0, 2)
    print(f"fuzzydrive: {n} runs in {agg.wall_time_s:.1f} s", file=err)
    print_tables(agg)
    if cells:
        print("\nPose feedback (ground-truth average error, cm):\n" + pose_table(cells))
    if out_dir is not None:
        t1 = time.monotonic()
        extra = pose_section(cells, out_dir / "figures") if cells else None
        rep = write_report(agg, results, out_dir, extra=extra)
        print(f"\nfuzzydrive: report {rep} ({time.monotonic() - t1:.1f} s)", file=err)
    if args.json:
        data = agg.to_json()
        if cells:
            data["pose"] = [dataclasses.asdict(c) for c in cells]
        print(json.dumps(json_clean(data), allow_nan=False))
    return 0 if agg.failed_runs == 0 else 1


def main_tune(args: argparse.Namespace) -> int:
    """`fuzzydrive tune`."""

    controllers = _list(args.controllers, tuple(TUNED), "controller")
    try:
        seeds = parse_seeds(args.tuning_seeds)
        scenarios = (
            list(TUNING_SCENARIOS)
            if args.scenario == "tuning"
            else make_scenarios(args.scenario, args.speed, args.offset)
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.budget < 1:
        raise CliError("--budget must be >= 1")
    if args.robot is not None and not Path(args.robot).is_file():
        raise CliError(f"--robot {args.robot}: no such file")
    if why := ensure_dir(args.output):
        raise CliError(why)
    try:
        with _executor_factory(args.dask) as factory:
            res = tune_all(
                controllers,
                scenarios,
                seeds,
                args.budget,
                args.output,
                disturbance=args.disturbance,
                jobs=args.jobs,
                executor_factory=factory,
                command=_command(),
                robot=args.robot,
                progress=None if args.quiet else sys.stderr,
            )
    except RuntimeError as exc:
        raise CliError(str(exc)) from None
    for r in res:
        print(
            f"{r.controller:>7}: J {r.cost_before:.3f} -> {r.cost_after:.3f} "
            f"({r.evaluations} evaluations) -> {r.file}"
            + (
                f"; near a bound: {', '.join(i['param'] for i in r.near_bound)}"
                if r.near_bound
                else ""
            )
        )
    if args.json:
        print(json.dumps([r.as_dict() for r in res]))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m fuzzydrive.experiment experiment|tune ...``)."""
    parser = argparse.ArgumentParser(prog="fuzzydrive")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    add_parser(sub)
    args = parser.parse_args(argv)
    try:
        result: int = args.func(args)
    except CliError as exc:
        print(f"fuzzydrive: error: {exc}", file=sys.stderr)
        return 2
    return result

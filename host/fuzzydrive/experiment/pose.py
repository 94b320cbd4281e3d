"""The ``pose`` scenario: what external pose feedback buys each controller.

Odometry drift (a wrong wheel diameter, slip) is invisible to an encoder-only controller: it
tracks its odometry well and the robot's true path drifts away. Here the simulator's overhead
camera (`fuzzydrive_sim.camera`: 10 Hz, 5 mm noise, 50-100 ms latency by default) sends
POSE_FIX frames from the ground truth and the robot fuses them (its ``pose_gain``), so the
odometry follows the truth and the controllers correct the true error. The runs: the paper's
circle and line (0.2 m/s, 0.22 m start offset) under ``odobias`` and ``all``, every controller,
pose feedback off (no camera) and on at a few fusion gains; scored by the ground-truth average
error and the control effort (RMS of the commanded turn rate's change, rad/s²).

Run it with the other scenarios (``fuzzydrive experiment --scenario pose``, or ``all``: the
report's pose section), or alone (N seeds, a folder of tuned_<controller>.toml whose
controllers use their tuned gains, the others their defaults); both run every controller under
the common traction limits with the tyres' slip, as every experiment run::

    python -m fuzzydrive.experiment.pose --seeds 10 --jobs 2 --params params/ --out out/pose
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from fuzzydrive.client.params import read_param_file
from fuzzydrive.experiment.aggregate import CTRL_LABEL
from fuzzydrive.experiment.core import TRACTION_ON, with_common
from fuzzydrive.experiment.figures import style
from fuzzydrive.experiment.runner import CONTROLLERS, RunResult, RunSpec, print_failures, run_many
from fuzzydrive.experiment.scenarios import Scenario, make_scenarios
from fuzzydrive.experiment.tune import constraint_params

#: Fusion gains (the ``pose_gain`` parameter, 1/1000); 0 = no camera at all (feedback off).
POSE_GAINS = (0, 50, 200, 500)
POSE_DISTURBANCES = ("odobias", "all")
#: The scenario's name (``fuzzydrive experiment --scenario pose``; ``all`` includes it).
POSE_SET = "pose"
#: Seeds of the pose scenario in `fuzzydrive experiment --scenario pose` (at most).
POSE_SEEDS = 10
#: The camera: rate [Hz], noise [m], latency [s] (jitter latency / 3: 50-100 ms).
DEFAULT_FEEDBACK = (10.0, 0.005, 0.075)


def gain_label(gain: int) -> str:
    """The run's gain-set label: ``pose_off`` or ``pose_g0.2`` (gain as a fraction)."""
    return "pose_off" if gain == 0 else f"pose_g{gain / 1000:g}"


def tuned_params(
    params_dir: Path | None, controllers: Iterable[str]
) -> dict[str, tuple[tuple[str, int], ...]]:
    """Each controller's tuned_<c>.toml from ``params_dir`` (without controller_mode); a
    controller without a file (or no folder) runs with the defaults."""
    out: dict[str, tuple[tuple[str, int], ...]] = {}
    if params_dir is None:
        return out
    for c in controllers:
        f = params_dir / f"tuned_{c}.toml"
        if f.is_file():
            items = read_param_file(f).items()
            out[c] = tuple((k, int(v)) for k, v in items if k != "controller_mode")
    return out


def pose_specs(
    seeds: Sequence[int],
    log_dir: Path,
    *,
    controllers: Sequence[str] = CONTROLLERS,
    gains: Sequence[int] = POSE_GAINS,
    disturbances: Sequence[str] = POSE_DISTURBANCES,
    scenarios: Sequence[Scenario] | None = None,
    params: dict[str, tuple[tuple[str, int], ...]] | None = None,
    feedback: tuple[float, float, float] = DEFAULT_FEEDBACK,
    constraints: tuple[tuple[str, int], ...] = (),
    overrides: tuple[str, ...] = (),
) -> list[RunSpec]:
    """Every run of the scenario (gain 0: no camera; else the camera and ``pose_gain``).

    ``constraints`` (the common limits of every controller) override each controller's own
    parameters, as in `core.Plan`; ``overrides`` are simulator overrides of every run (e.g.
    `core.TRACTION_ON`)."""
    scs = list(scenarios) if scenarios is not None else make_scenarios("all")
    per = params or {}
    out: list[RunSpec] = []
    for g in gains:
        label = gain_label(g)
        for seed in seeds:
            for sc in scs:
                for d in disturbances:
                    for c in controllers:
                        base = with_common(per.get(c, ()), constraints)
                        out.append(
                            RunSpec(
                                scenario=sc,
                                controller=c,
                                seed=seed,
                                disturbance=d,
                                log_path=log_dir / label / sc.name / d / f"{c}_seed{seed}.csv",
                                params=base if g == 0 else (*base, ("pose_gain", g)),
                                gains=label,
                                pose_feedback=None if g == 0 else feedback,
                                overrides=overrides,
                            )
                        )
    return out


@dataclass(frozen=True)
class PoseCell:
    """One (path, disturbance, controller, fusion gain) over its seeds: mean and std."""

    scenario: str
    disturbance: str
    controller: str
    gain: float  #: fusion gain (0 = feedback off)
    runs: int
    gt_avg_error_cm: float
    gt_avg_error_sd: float
    odo_avg_error_cm: float
    gt_final_error_cm: float
    effort_rad_s2: float  #: omega_rate_rms


def _ms(v: list[float]) -> tuple[float, float]:
    a = np.array([x for x in v if x is not None and math.isfinite(x)], dtype=float)
    if len(a) == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def pose_cells(results: Iterable[RunResult]) -> list[PoseCell]:
    """The runs grouped into cells (failed runs left out: `print_failures` reports them)."""
    groups: dict[tuple[str, str, str, float], list[RunResult]] = {}
    for r in results:
        if not r.ok:
            continue
        s = r.spec
        gain = dict(s.params).get("pose_gain", 0) / 1000 if s.pose_feedback else 0.0
        groups.setdefault((s.scenario.name, s.disturbance, s.controller, gain), []).append(r)
    out: list[PoseCell] = []
    for (sc, d, c, g), rs in sorted(groups.items()):

        def col(name: str, rs: list[RunResult] = rs) -> list[float]:
            return [float(v) for r in rs if (v := r.metrics.get(name)) is not None]

        gt, gt_sd = _ms(col("gt_avg_error_cm"))
        out.append(
            PoseCell(
                sc,
                d,
                c,
                g,
                len(rs),
                gt,
                gt_sd,
                _ms(col("odo_avg_error_cm"))[0],
                _ms(col("gt_final_error_cm"))[0],
                _ms(col("omega_rate_rms"))[0],
            )
        )
    return out


def pose_table(cells: Sequence[PoseCell]) -> str:
    """A Markdown table: ground-truth average error [cm] per fusion gain, each path,
    disturbance and controller, with the odometry's own error and the effort beside it."""
    gains = sorted({c.gain for c in cells})
    head = ["path", "disturbance", "controller"]
    head += [("off" if g == 0 else f"g = {g:g}") + " truth (cm)" for g in gains]
    head += ["odometry, off / best (cm)", "effort, off / best (rad/s²)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    by = {(c.scenario, c.disturbance, c.controller, c.gain): c for c in cells}
    keys = sorted({(c.scenario, c.disturbance, c.controller) for c in cells})
    for sc, d, ctrl in keys:
        row = [sc, d, ctrl]
        have = [by[(sc, d, ctrl, g)] for g in gains if (sc, d, ctrl, g) in by]
        for g in gains:
            c = by.get((sc, d, ctrl, g))
            row.append("—" if c is None else f"{c.gt_avg_error_cm:.2f} ± {c.gt_avg_error_sd:.2f}")
        off = by.get((sc, d, ctrl, 0.0))
        best = min(have, key=lambda c: c.gt_avg_error_cm) if have else None
        row.append(
            "—" if off is None or best is None
            else f"{off.odo_avg_error_cm:.2f} / {best.odo_avg_error_cm:.2f}"
        )  # fmt: skip
        row.append(
            "—" if off is None or best is None
            else f"{off.effort_rad_s2:.2f} / {best.effort_rad_s2:.2f}"
        )  # fmt: skip
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def pose_figure(cells: Sequence[PoseCell], path: Path) -> Path:
    """The Pareto figure: ground-truth average error against control effort, one line per
    controller through its fusion gains (labelled), one panel per path and disturbance."""
    # matplotlib only when a figure is drawn (a second of start-up otherwise)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure  # noqa: PLC0415

    scs = sorted({c.scenario for c in cells})
    ds = sorted({c.disturbance for c in cells})
    fig = Figure(figsize=(5.2 * len(scs), 3.8 * len(ds)))
    axes = fig.subplots(len(ds), len(scs), squeeze=False)
    ctrls = [c for c in CONTROLLERS if any(x.controller == c for x in cells)]
    for i, d in enumerate(ds):
        for j, sc in enumerate(scs):
            ax = axes[i][j]
            for ctrl in ctrls:
                pts = sorted(
                    (
                        c
                        for c in cells
                        if (c.scenario, c.disturbance, c.controller) == (sc, d, ctrl)
                    ),
                    key=lambda c: c.gain,
                )
                if not pts:
                    continue
                xs = [c.effort_rad_s2 for c in pts]
                ys = [c.gt_avg_error_cm for c in pts]
                colour, ls, marker = style(ctrl)
                ax.plot(
                    xs,
                    ys,
                    color=colour,
                    ls=ls,
                    marker=marker,
                    label=CTRL_LABEL.get(ctrl, ctrl),
                    ms=4,
                )
                for c, x, y in zip(pts, xs, ys, strict=True):
                    ax.annotate(
                        "off" if c.gain == 0 else f"{c.gain:g}",
                        (x, y),
                        textcoords="offset points",
                        xytext=(3, 3),
                        fontsize=7,
                        color=colour,
                    )
            ax.set_ylim(bottom=0)
            ax.set_title(f"{sc}, {d}")
            ax.set_xlabel("control effort: RMS d(omega_cmd)/dt [rad/s²]")
            ax.set_ylabel("ground-truth avg error [cm]")
            ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Pose feedback (POSE_FIX, 10 Hz camera): error vs effort, labels = fusion gain")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def pose_section(
    cells: Sequence[PoseCell], fig_dir: Path
) -> tuple[list[str], list[tuple[str, Path]]]:
    """The report's pose-feedback section (Markdown lines) and its figure (caption, path)."""
    fig = pose_figure(cells, fig_dir / "pose-pareto.png")
    lines = [
        "## Pose feedback (overhead camera, POSE_FIX fused on board)",
        "",
        "The paper's paths under `odobias` and `all` with a simulated overhead camera (10 Hz, "
        "5 mm noise, 50-100 ms latency) fused at `pose_gain` (off = no camera). Metric: "
        "average position error against ground truth [cm] (mean ± sd over seeds); effort: RMS "
        "of the commanded turn rate's change [rad/s²].",
        "",
        pose_table(cells),
        "",
    ]
    return lines, [
        ("pose feedback: ground-truth error against control effort per fusion gain", fig)
    ]


def run_pose(
    seeds: Sequence[int],
    log_dir: Path,
    *,
    jobs: int = 1,
    progress: TextIO | None = None,
    **plan: Any,
) -> tuple[list[PoseCell], list[RunResult]]:
    """Run the scenario (`pose_specs` takes ``plan``); the cells and every run's result."""
    results = run_many(pose_specs(seeds, log_dir, **plan), jobs, progress=progress)
    return pose_cells(results), results


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m fuzzydrive.experiment.pose``: run, print the table, write the figure."""
    p = argparse.ArgumentParser(prog="python -m fuzzydrive.experiment.pose", description=__doc__)
    p.add_argument("--seeds", type=int, default=10, help="seeds 1..N (10)")
    p.add_argument("--jobs", "-j", type=int, default=1)
    p.add_argument("--params", type=Path, default=None, help="folder of tuned_<controller>.toml")
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument("--gains", default=",".join(str(g) for g in POSE_GAINS), help="pose_gain list")
    p.add_argument("--out", type=Path, default=Path("out/pose"))
    p.add_argument("--json", action="store_true", help="print the cells as JSON (last line)")
    args = p.parse_args(argv)
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad or args.seeds < 1 or args.jobs < 1:
        print(f"pose: bad --controllers {bad} / --seeds / --jobs", file=sys.stderr)
        return 2
    try:
        gains = [int(g) for g in args.gains.split(",")]
    except ValueError:
        print(f"pose: --gains {args.gains!r}: integers 0..1000", file=sys.stderr)
        return 2
    cells, results = run_pose(
        list(range(1, args.seeds + 1)),
        args.out / "logs",
        jobs=args.jobs,
        progress=sys.stderr,
        controllers=controllers,
        gains=gains,
        params=tuned_params(args.params, controllers),
        constraints=tuple(constraint_params(None).items()),
        overrides=TRACTION_ON,
    )
    failed = print_failures(results)
    print(pose_table(cells))
    fig = pose_figure(cells, args.out / "pose-pareto.png")
    print(f"figure: {fig}", file=sys.stderr)
    if args.json:
        print(json.dumps([asdict(c) for c in cells]))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""Fair baselines: tune each controller's parameters the same way, over wide bounds.

The paper's third research gap is a baseline PID that was not optimised. Here every controller
gets the same treatment:

* **Tuned parameters** (`TUNED`, one table): the outer loop's base gains ``kp_base``,
  ``ki_base``, ``kd_base``, the along-track gain ``kx_along`` and the input scalings ``e_max``
  and ``edot_max`` (the normalisers of the inputs ē and ē': the fuzzy rule base's input ranges,
  and for every controller the saturation of its P and D terms); ``flc`` has no integral, so no
  ``ki_base``.
* **Bounds** (`BOUNDS`, physical units) are wide, so that the optimiser and not its limits
  decides: kp_base 0.2-30 rad/s, ki_base 0-30 rad/s², kd_base 0-30 rad/s, kx_along 0-20 1/s,
  e_max 0.05-1.5 m, edot_max 0.02-1 m/s (why these: `BOUNDS`). A tuned value within
  `NEAR_BOUND_FRACTION` of its range from a bound is a warning (stderr, the tuned file's banner,
  ``near_bound`` in the summary).
* **Same constraints** for all: `constraint_params` (the firmware's limits on the commanded
  acceleration and turn-rate change, ``accel_max`` and ``omega_rate_max``, from the tyres'
  friction: `fuzzydrive_sim.robot.traction_limits`) is written into every tuned file, and every
  tuning run has the plant's slip model on (`core.TRACTION_ON`).
* **Tuning scenarios** `TUNING_SCENARIOS` (T1-T4: both paths, four speeds, start offsets and
  headings), seeds 1000-1001, disturbance ``all``: disjoint from the evaluation (the paper's
  0.22 m start at 0.2 m/s and the envelope's other cells, seeds 1..N).
* **Cost** (lower is better), the mean over the tuning runs of::

      J = RMS position error vs odometry [cm]
          + 0.5 x cross-track overshoot [cm]
          + 0.1 x RMS of d(omega_cmd)/dt [rad/s^2]

  and 1000 for a run that does not finish. Odometry, not ground truth: a robot cannot measure
  the truth either, so tuning on it would be unfair to the robot's own procedure.
* **Optimiser**, two phases within at most ``budget`` cost evaluations, the same for every
  controller: `scipy.optimize.differential_evolution` (a global method) with a fixed seed for
  `DE_SHARE` of the budget, ``vectorized=True`` (a whole generation's runs go to the executor at
  once), no polish, a population of `DEFAULT_POPULATION` that starts as the firmware defaults
  plus a seeded Latin hypercube; then `scipy.optimize.minimize` (Nelder-Mead with the bounds)
  from the best point so far, in coordinates scaled to the unit cube, with the rest of the
  budget (its first simplex, steps of `LOCAL_STEP` of each range, is one batch; restarted with
  half the step when it converges early). Ten generations of a population of 20 in six
  dimensions barely move from the best point of the first population; the refinement is what
  lowers the cost. The defaults are evaluated first and the best
  evaluated point is kept, so the cost never gets worse. The simulator is deterministic, so the
  result is reproducible.
"""

from __future__ import annotations

import json
import math
import re
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np
import numpy.typing as npt

from fuzzydrive.client.params import host_unit, lookup, to_physical, to_wire, write_param_file
from fuzzydrive.experiment.core import TRACTION_ON
from fuzzydrive.experiment.runner import (
    ExecutorFactory,
    RunResult,
    RunSpec,
    default_executor,
    run_many,
)
from fuzzydrive.experiment.scenarios import TUNING_CELLS, Scenario
from fuzzydrive.progress import progress_bar
from fuzzydrive_sim.robot import traction_limits

#: Parameters tuned per controller (one table: a new controller is one line). PID tunes e_max
#: and edot_max too: its law is K_p ē + K_i ∫ē + K_d ē' on the same saturated inputs, so they are
#: its saturation limits; tuned without them (the fuzzy controllers with), PID's paper-circle
#: error was 1.71 cm against the hybrid's 1.08, with them 1.09: the gap was the extra parameters.
TUNED: dict[str, tuple[str, ...]] = {
    "pid": ("kp_base", "ki_base", "kd_base", "kx_along", "e_max", "edot_max"),
    "flc": ("kp_base", "kd_base", "kx_along", "e_max", "edot_max"),
    "hybrid": ("kp_base", "ki_base", "kd_base", "kx_along", "e_max", "edot_max"),
    # Kanayama's lateral gain is kp_base scaled by |v_r| / 0.256 m/s: the same six as PID
    "kanayama": ("kp_base", "ki_base", "kd_base", "kx_along", "e_max", "edot_max"),
    # alg2 (the paper's literal Algorithm 2) has no outer loop, so nothing here to tune: an
    # ablation, run on its defaults
}
#: Search bounds in the host's physical units (rad/s, rad/s², rad/s, 1/s, m, m/s).
#:
#: * Gains: 0-30 (kx_along 0-20), the firmware's widened ranges; kp_base >= 0.2 rad/s (a zero
#:   proportional gain cannot close a start offset). The tuned values of the old 0-8 search
#:   sat on its top for every controller; 30 is almost four times that.
#: * e_max 50-1500 mm: below 5 cm the cross-track input ē saturates for any error beyond the
#:   odometry's few-centimetre noise and the fuzzy schedule becomes a switch; above 1.5 times
#:   the largest start offset of the envelope (1 m) ē stays under 0.67 and the rule base's
#:   outer sets never fire. The paper's 500 mm is inside.
#: * edot_max 20-1000 mm/s: ė_y = v_r sin e_θ - ω e_x is at most about the path speed (0.1-0.5
#:   m/s) plus the along-track term, so above twice the top speed ē' never leaves the centre
#:   sets; below 20 mm/s (a 12° heading error at the slowest 0.1 m/s) it saturates on every
#:   correction. The paper's 200 mm/s is inside.
BOUNDS: dict[str, tuple[float, float]] = {
    "kp_base": (0.2, 30.0),
    "ki_base": (0.0, 30.0),
    "kd_base": (0.0, 30.0),
    "kx_along": (0.0, 20.0),
    "e_max": (0.05, 1.5),
    "edot_max": (0.02, 1.0),
}
#: A tuned value closer than this fraction of its range to a bound is reported.
NEAR_BOUND_FRACTION = 0.02
#: Lower bounds that are physical, not a choice of the search: a gain cannot be negative, so a
#: tuned value there means "this term off", not "the search stopped at its limit".
PHYSICAL_LOWER_BOUNDS = frozenset({"ki_base", "kd_base", "kx_along"})


def constraint_params(robot: str | None = None) -> dict[str, int]:
    """The limits every controller is tuned and evaluated under (wire units): the ``accel_max``
    and ``omega_rate_max`` that the robot's tyres allow (`fuzzydrive_sim.robot.traction_limits`:
    friction coefficient and weight on the drive wheels from the robot file).

    Raises
    ------
    RobotFileError
        ``robot`` is not a valid robot file.
    """
    return traction_limits(robot).params()


#: The tuning scenarios T1-T4 (`scenarios.TUNING_CELLS`: the envelope cells held out of its
#: evaluation), disjoint from every evaluation cell (the paper's 0.22 m start at 0.2 m/s and
#: the envelope's other cells). Offsets: the path's origin to the robot's right.
TUNING_SCENARIO_LABELS = tuple(TUNING_CELLS)
TUNING_SCENARIOS: tuple[Scenario, ...] = tuple(c.scenario() for c in TUNING_CELLS.values())
DEFAULT_TUNING_SEEDS = (1000, 1001)
DEFAULT_TUNING_DISTURBANCE = "all"
#: Cost evaluations per controller (each is len(scenarios) x len(seeds) runs).
DEFAULT_BUDGET = 300
#: Differential evolution's population (the same for every controller, whatever its dimension).
DEFAULT_POPULATION = 20
#: The optimiser's seed (its Latin hypercube and its mutations).
OPTIMIZER_SEED = 12345
#: The share of the budget for differential evolution; the Nelder-Mead refinement has the rest.
DE_SHARE = 0.5
#: The refinement's first simplex: a step of this fraction of each parameter's range; halved at
#: each restart, which stops below `LOCAL_MIN_STEP`.
LOCAL_STEP = 0.1
LOCAL_MIN_STEP = 1e-3
W_OVERSHOOT = 0.5
W_EFFORT = 0.1
FAILED_RUN_COST = 1000.0


def describe_scenario(sc: Scenario) -> str:
    """A scenario with its label (T1-T4 for a tuning scenario), speed, offset and heading."""
    label = ""
    if sc in TUNING_SCENARIOS:
        label = TUNING_SCENARIO_LABELS[TUNING_SCENARIOS.index(sc)] + " "
    return f"{label}{sc.describe()}, heading {math.degrees(sc.offset_heading_rad):+.0f}°"


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"1000-1003"``, ``"5,7,9"`` or a mix (``"1-3,10"``)."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            a, b = part.split("-", 1) if not part.startswith("-") else ("-" + part[1:], "")
            lo, hi = int(a), int(b)
            out.extend(range(lo, hi + 1))
        else:
            out.append(int(part))
    if not out:
        raise ValueError(f"no seeds in {text!r}")
    bad = [s for s in out if s < 0]
    if bad:
        raise ValueError(f"--tuning-seeds {text!r}: seed {bad[0]}: must be >= 0")
    return out


def seeds_text(seeds: list[int]) -> str:
    """``1000..1003`` for consecutive seeds, else ``5,7,9`` (`tuning_seeds_of` reads both)."""
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}..{seeds[-1]}"
    return ",".join(str(s) for s in seeds)


_SEEDS_RE = re.compile(r"tuning seeds (-?\d+(?:\.\.-?\d+|(?:,-?\d+)*))")


def tuning_seeds_of(path: str | Path) -> list[int] | None:
    """The tuning seeds named in a tuned file's banner (None: not a tuner's file)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError:
        return None
    banner = " ".join(ln.lstrip("# ") for ln in text.splitlines() if ln.startswith("#"))
    m = _SEEDS_RE.search(banner)
    if m is None:
        return None
    spec = m.group(1)
    if ".." in spec:
        lo, hi = spec.split("..")
        return list(range(int(lo), int(hi) + 1))
    return [int(x) for x in spec.split(",")]


def run_cost(m: dict[str, float | None], ok: bool) -> float:
    """The cost J of one run from its metrics (see the module docstring)."""
    rms = m.get("odo_rms_error_cm")
    if not ok or rms is None or not math.isfinite(rms):
        return FAILED_RUN_COST
    return (
        float(rms)
        + W_OVERSHOOT * float(m.get("overshoot_cm") or 0.0)
        + W_EFFORT * float(m.get("omega_rate_rms") or 0.0)
    )


def default_gains(controller: str) -> dict[str, int]:
    """The firmware defaults of the tuned parameters (wire units)."""
    return {n: int(lookup(n).default) for n in TUNED[controller]}


def near_bounds(gains: dict[str, int]) -> list[dict[str, Any]]:
    """The tuned values within `NEAR_BOUND_FRACTION` of their range from a bound of `BOUNDS`."""
    out: list[dict[str, Any]] = []
    for n, w in gains.items():
        lo, hi = BOUNDS[n]
        v = float(to_physical(lookup(n), w))
        margin = NEAR_BOUND_FRACTION * (hi - lo)
        for side, b in (("lower", lo), ("upper", hi)):
            if abs(v - b) <= margin + 1e-12:
                physical = side == "lower" and n in PHYSICAL_LOWER_BOUNDS and b == 0.0
                out.append(
                    {
                        "param": n,
                        "value": v,
                        "unit": host_unit(lookup(n)),
                        "side": side,
                        "bound": b,
                        "note": (
                            "a gain cannot be negative: the tuner "
                            + ("turned this term off" if v == 0 else "all but turned this term off")
                        )
                        if physical
                        else "the search bound may limit the result: widen BOUNDS",
                    }
                )
    return out


def near_bound_text(controller: str, item: dict[str, Any]) -> str:
    """One line for a near-bound value (stderr warning and the tuned file's banner)."""
    return (
        f"tuned {controller} {item['param']} = {item['value']:g} {item['unit']} is within "
        f"{100 * NEAR_BOUND_FRACTION:g} % of its {item['side']} bound {item['bound']:g} "
        f"({item['note']})"
    )


@dataclass
class TuneResult:
    """Outcome of tuning one controller."""

    controller: str
    before: dict[str, int]  #: wire values at the start (defaults)
    after: dict[str, int]  #: tuned wire values
    cost_before: float
    cost_after: float
    evaluations: int
    file: Path | None = None
    runs: int = 0  #: simulated runs (evaluations x runs per evaluation)
    near_bound: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        def phys(v: dict[str, int]) -> dict[str, Any]:
            return {k: to_physical(lookup(k), w) for k, w in v.items()}

        return {
            "controller": self.controller,
            "before": phys(self.before),
            "after": phys(self.after),
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "evaluations": self.evaluations,
            "runs": self.runs,
            "near_bound": self.near_bound,
            "file": str(self.file) if self.file else None,
        }


Key = tuple[tuple[str, int], ...]


class CostFunction:
    """J(gains) over the tuning runs, evaluated through an executor in batches, memoised."""

    def __init__(  # noqa: PLR0917
        self,
        controller: str,
        scenarios: list[Scenario],
        seeds: list[int],
        disturbance: str,
        jobs: int,
        executor: Executor | None,
        log_dir: Path,
        robot: str | None = None,
        on_result: Callable[[RunResult], None] | None = None,
    ) -> None:
        self.controller = controller
        self.robot = robot  # a simulator robot file (None: the paper's robot)
        self.scenarios = scenarios
        self.seeds = seeds
        self.disturbance = disturbance
        self.jobs = jobs
        self.executor = executor
        self.log_dir = log_dir
        self.on_result = on_result
        self.cache: dict[Key, float] = {}
        self.evaluations = 0
        self.runs = 0
        self.best: tuple[float, dict[str, int]] | None = None  # the first best evaluated
        self.last_failures: list[str] = []  # what went wrong in the last evaluation's runs

    @property
    def runs_per_evaluation(self) -> int:
        return len(self.scenarios) * len(self.seeds)

    def params(self, gains: dict[str, int]) -> Key:
        p = dict(gains)
        p.update(constraint_params(self.robot))
        return tuple(sorted(p.items()))

    def __call__(self, gains: dict[str, int]) -> float:
        return self.many([gains])[0]

    def many(self, points: list[dict[str, int]]) -> list[float]:
        """J of each point; the runs of every new point go to the executor in one batch."""
        keys = [self.params(g) for g in points]
        new: list[Key] = list(dict.fromkeys(k for k in keys if k not in self.cache))
        specs = [
            RunSpec(
                scenario=sc,
                controller=self.controller,
                seed=s,
                disturbance=self.disturbance,
                # one log per slot of the batch, overwritten by the next batch
                log_path=self.log_dir / f"{self.controller}_{slot:03d}_{i}{sc.name}_{s}.csv",
                params=key,
                gains="tuning",
                robot=self.robot,
                overrides=TRACTION_ON,  # the tyres' slip, as in every evaluation run
            )
            for slot, key in enumerate(new)
            for i, sc in enumerate(self.scenarios)
            for s in self.seeds
        ]
        res = run_many(specs, jobs=self.jobs, executor=self.executor, on_result=self.on_result)
        self.runs += len(res)
        self.last_failures = [
            f"{r.spec.scenario.name} seed {r.spec.seed}: {r.error or r.outcome}"
            for r in res
            if not r.ok
        ]
        n = self.runs_per_evaluation
        for j, key in enumerate(new):
            cost = float(np.mean([run_cost(r.metrics, r.ok) for r in res[j * n : (j + 1) * n]]))
            self.cache[key] = cost
            self.evaluations += 1
            if self.best is None or cost < self.best[0]:
                self.best = (cost, dict(points[keys.index(key)]))
        return [self.cache[k] for k in keys]


def _to_gains(names: tuple[str, ...], x: npt.NDArray[np.float64]) -> dict[str, int]:
    """Physical values (one per name, clipped to `BOUNDS`) in wire units."""
    out: dict[str, int] = {}
    for n, xi in zip(names, x, strict=True):
        lo, hi = BOUNDS[n]
        out[n] = to_wire(lookup(n), min(max(float(xi), lo), hi))
    return out


def _to_physical(names: tuple[str, ...], gains: dict[str, int]) -> npt.NDArray[np.float64]:
    return np.array([float(to_physical(lookup(n), gains[n])) for n in names], dtype=np.float64)


class _BudgetSpent(Exception):
    """The local refinement asked for a new point with the budget spent."""


def search(
    f: CostFunction,
    names: tuple[str, ...],
    start: dict[str, int],
    budget: int,
    *,
    population: int = DEFAULT_POPULATION,
    seed: int = OPTIMIZER_SEED,
    de_share: float | None = DE_SHARE,
) -> None:
    """Differential evolution, then a bounded Nelder-Mead refinement, in ``budget`` evaluations.

    Phase 1: differential evolution over `BOUNDS` with ``de_share`` of the budget (at least two
    populations; None: all of it, and no phase 2). The first population is ``start`` and a seeded
    Latin hypercube; one generation is one batch of ``f`` (``vectorized=True``). A budget smaller
    than two populations is a seeded random search: the start and ``budget - 1`` hypercube
    points, then phase 2 if any budget is left.

    Phase 2: `scipy.optimize.minimize` with ``method="Nelder-Mead"`` and the bounds, from the best
    point so far, in coordinates scaled to the unit cube, until ``f`` has made ``budget``
    evaluations. Its first simplex is that point and one step of `LOCAL_STEP` of the range along
    each axis (inwards at a bound), evaluated as one batch; when it converges before the budget
    is spent it restarts from the best point with half the step (down to `LOCAL_MIN_STEP`).

    The best point is in ``f.best``.
    """
    # scipy here only when used (its submodules add ~0.3 s to every command's start-up)
    from scipy.optimize import differential_evolution, minimize  # noqa: PLC0415
    from scipy.stats import qmc  # noqa: PLC0415

    lo = np.array([BOUNDS[n][0] for n in names])
    hi = np.array([BOUNDS[n][1] for n in names])
    size = max(1, min(population, budget))
    cube = qmc.LatinHypercube(d=len(names), seed=seed).random(size - 1)
    init = np.vstack([_to_physical(names, start), lo + cube * (hi - lo)])
    de_budget = budget if de_share is None else min(budget, max(2 * size, round(de_share * budget)))
    generations = de_budget // size - 1
    if size < 5 or generations < 1:  # differential_evolution needs 5 members and 1 generation
        f.many([_to_gains(names, x) for x in init])
    else:

        def batch(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            # x: (dimensions, members) with vectorized=True
            return np.array(f.many([_to_gains(names, col) for col in x.T]))

        differential_evolution(
            batch,
            list(zip(lo, hi, strict=True)),
            init=init,
            maxiter=generations,
            polish=False,
            vectorized=True,
            updating="deferred",
            seed=seed,
        )
    if de_share is None:
        return

    def gains_at(u: npt.NDArray[np.float64]) -> dict[str, int]:
        return _to_gains(names, lo + np.clip(u, 0.0, 1.0) * (hi - lo))

    def cost(u: npt.NDArray[np.float64]) -> float:
        g = gains_at(u)
        if f.params(g) not in f.cache and f.evaluations >= budget:
            raise _BudgetSpent
        return f(g)

    step = LOCAL_STEP
    axes = np.eye(len(names))
    while f.evaluations < budget and step >= LOCAL_MIN_STEP:
        assert f.best is not None
        best_before = f.best[0]
        u0 = (_to_physical(names, f.best[1]) - lo) / (hi - lo)
        simplex = np.vstack(
            [u0]
            + [u0 + (step if ui + step <= 1 else -step) * e for ui, e in zip(u0, axes, strict=True)]
        )
        room = budget - f.evaluations  # u0 is evaluated already
        f.many([gains_at(u) for u in simplex[: room + 1]])  # one batch; cached for minimize
        try:
            minimize(
                cost,
                u0,
                method="Nelder-Mead",
                bounds=[(0.0, 1.0)] * len(names),
                options={
                    "initial_simplex": simplex,
                    "maxfev": 50 * budget,  # calls, cached ones too: the budget stops it first
                    "xatol": 1e-4,  # below the wire values' resolution: converged = stuck
                    "fatol": 1e-4,
                },
            )
        except _BudgetSpent:
            return
        if f.best[0] >= best_before:
            step /= 2  # converged without a gain: a smaller simplex around the best


def tune_controller(
    controller: str,
    scenarios: list[Scenario] | tuple[Scenario, ...] = TUNING_SCENARIOS,
    seeds: list[int] | tuple[int, ...] = DEFAULT_TUNING_SEEDS,
    budget: int = DEFAULT_BUDGET,
    *,
    disturbance: str = DEFAULT_TUNING_DISTURBANCE,
    jobs: int = 1,
    executor: Executor | None = None,
    progress: TextIO | None = None,
    robot: str | None = None,
    population: int = DEFAULT_POPULATION,
) -> TuneResult:
    """Tune one controller's parameters (`search`, at most ``budget`` cost evaluations).

    Returns
    -------
    TuneResult
        Before/after parameters and costs; ``cost_after <= cost_before`` by construction (the
        defaults are evaluated first and kept when nothing better is found).
    """
    names = TUNED[controller]
    start = default_gains(controller)
    with tempfile.TemporaryDirectory(prefix="fd-tune-") as tmp:
        n_runs = budget * len(scenarios) * len(seeds)
        bar = progress_bar(n_runs, f"tune {controller}", progress)

        def on_result(r: RunResult) -> None:
            bar.update(1)
            if f.best is not None:
                bar.set_postfix_str(
                    f"{f.evaluations} evaluations, best J {f.best[0]:.3f}", refresh=False
                )

        f = CostFunction(
            controller,
            list(scenarios),
            list(seeds),
            disturbance,
            jobs,
            executor,
            Path(tmp),
            robot,
            on_result=on_result,
        )
        try:
            cost0 = f(start)
            if f.last_failures:  # the firmware defaults must run: else the setup is broken
                raise RuntimeError(
                    f"tuning {controller}: {len(f.last_failures)} of the defaults' tuning runs "
                    f"failed (first: {f.last_failures[0].splitlines()[0]}); nothing to tune from"
                )
            search(f, names, start, budget, population=population)
        finally:
            bar.total = bar.n  # the search may converge before its budget
            bar.close()
    assert f.best is not None
    cost_best, gains_best = f.best
    return TuneResult(
        controller,
        start,
        gains_best,
        cost0,
        cost_best,
        f.evaluations,
        runs=f.runs,
        near_bound=near_bounds(gains_best),
    )


def tune_all(
    controllers: list[str],
    scenarios: list[Scenario] | tuple[Scenario, ...] = TUNING_SCENARIOS,
    seeds: list[int] | tuple[int, ...] = DEFAULT_TUNING_SEEDS,
    budget: int = DEFAULT_BUDGET,
    out_dir: Path = Path("params"),
    *,
    disturbance: str = DEFAULT_TUNING_DISTURBANCE,
    jobs: int = 1,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    warnings: TextIO | Literal["stderr"] | None = "stderr",
    command: str = "",
    robot: str | None = None,
    population: int = DEFAULT_POPULATION,
) -> list[TuneResult]:
    """Tune each controller and write ``out_dir/tuned_<controller>.toml`` and a summary.

    The summary is ``out_dir/tune_summary.json`` and ``tune_summary.md`` (cost before/after,
    parameters, seeds, budget, the cost's definition, the values near a bound). A value near a
    bound is also a warning on ``warnings`` (default: `sys.stderr` at the call; None: none) and
    in the file's banner.
    ``executor_factory`` (or ``jobs > 1``: processes) gives the executor every evaluation uses.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    warn = sys.stderr if warnings == "stderr" else warnings
    seeds = list(seeds)
    scenarios = list(scenarios)
    use_pool = executor_factory is not None or jobs > 1
    ex = (executor_factory or default_executor)(jobs) if use_pool else None
    results: list[TuneResult] = []
    try:
        for c in controllers:
            if progress is not None:
                print(
                    f"fuzzydrive: tuning {c} ({', '.join(TUNED[c])}; {budget} evaluations of "
                    f"{len(scenarios) * len(seeds)} runs max)",
                    file=progress,
                )
            r = tune_controller(
                c,
                scenarios,
                seeds,
                budget,
                disturbance=disturbance,
                jobs=jobs,
                executor=ex,
                progress=progress,
                robot=robot,
                population=population,
            )
            params = dict(r.after)
            params.update(constraint_params(robot))
            path = out_dir / f"tuned_{c}.toml"
            for item in r.near_bound:
                if warn is not None:
                    print(f"fuzzydrive: warning: {near_bound_text(c, item)}", file=warn)
            near = (
                "".join(f"\nWARNING: {near_bound_text(c, item)}." for item in r.near_bound)
                if r.near_bound
                else f"\nNo tuned value within {100 * NEAR_BOUND_FRACTION:g} % of a bound."
            )
            header = (
                f"GENERATED by `fuzzydrive tune` ({command or 'see docs/experiments.md'}).\n"
                f"Do not edit: re-run the tuner. Controller {c}; tuning seeds "
                f"{seeds_text(seeds)} ({disturbance}); scenarios "
                f"{'; '.join(describe_scenario(s) for s in scenarios)}; budget {budget}, "
                f"{r.evaluations} evaluations (differential evolution, seed {OPTIMIZER_SEED}, "
                f"then Nelder-Mead).\n"
                f"Cost J (mean over runs of RMS odometry error [cm] + {W_OVERSHOOT} x overshoot "
                f"[cm] + {W_EFFORT} x RMS d(omega)/dt [rad/s^2]): {r.cost_before:.3f} with the "
                f"defaults -> {r.cost_after:.3f}.\n"
                f"accel_max and omega_rate_max are the common limits of every controller "
                f"(the tyres' traction_limits)." + near
            )
            write_param_file(path, params, header=header)
            r.file = path
            results.append(r)
    finally:
        if ex is not None:
            ex.shutdown(wait=True)
    summary = {
        "seeds": seeds,
        "disturbance": disturbance,
        "scenarios": [describe_scenario(s) for s in scenarios],
        "budget": budget,
        "optimizer": f"scipy.optimize.differential_evolution for {100 * DE_SHARE:g} % of the "
        f"budget (vectorized, no polish, population {population}: the defaults + a Latin "
        f"hypercube, seed {OPTIMIZER_SEED}), then scipy.optimize.minimize Nelder-Mead with the "
        f"bounds from the best point (unit-cube coordinates, first simplex steps "
        f"{LOCAL_STEP:g} of each range, halved at each restart) for the rest",
        "bounds": {n: list(b) for n, b in BOUNDS.items()},
        "near_bound_fraction": NEAR_BOUND_FRACTION,
        "constraints": constraint_params(robot),
        "cost": f"mean over runs of rms_odo_cm + {W_OVERSHOOT}*overshoot_cm + "
        f"{W_EFFORT}*rms_domega_dt; {FAILED_RUN_COST} for a failed run",
        "command": command,
        "controllers": [r.as_dict() for r in results],
    }
    (out_dir / "tune_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    lines = [
        "# Tuning summary (generated by `fuzzydrive tune`)",
        "",
        f"Command: `{command}`" if command else "",
        "",
        f"Tuning seeds {seeds_text(seeds)}, disturbance `{disturbance}`, scenarios: "
        + "; ".join(describe_scenario(s) for s in scenarios)
        + f". Budget {budget} cost evaluations per controller ({summary['optimizer']}). "
        f"Common limits of every controller (the tyres' traction_limits): "
        + ", ".join(
            f"{k} = {to_physical(lookup(k), v)} {host_unit(lookup(k))}"
            for k, v in constraint_params(robot).items()
        )
        + ".",
        "",
        f"Cost J = mean over runs of RMS odometry position error [cm] + {W_OVERSHOOT} × "
        f"cross-track overshoot [cm] + {W_EFFORT} × RMS dω/dt [rad/s²].",
        "",
        "Bounds: "
        + ", ".join(f"{n} {lo:g}–{hi:g} {host_unit(lookup(n))}" for n, (lo, hi) in BOUNDS.items())
        + ".",
        "",
        "| controller | J defaults | J tuned | evaluations | tuned parameters | near_bound |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        g = ", ".join(f"{k} {to_physical(lookup(k), v)}" for k, v in r.after.items())
        nb = "; ".join(
            f"{i['param']} at its {i['side']} bound {i['bound']:g} ({i['note']})"
            for i in r.near_bound
        )
        lines.append(
            f"| {r.controller} | {r.cost_before:.3f} | {r.cost_after:.3f} | {r.evaluations} "
            f"| {g} | {nb or 'none'} |"
        )
    (out_dir / "tune_summary.md").write_text("\n".join(lines) + "\n")
    return results

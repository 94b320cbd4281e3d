"""Fair baselines: tune each controller's base gains the same way before comparing them.

The paper's third research gap is a baseline PID that was not optimised. Here every controller
gets the same treatment:

* **Tuned parameters**: the outer loop's base gains — ``kp_base``, ``ki_base``, ``kd_base`` and
  the along-track gain ``kx_along`` (``flc`` has no integral, so ``ki_base`` is not tuned).
* **Same smoothness limit** for all: ``omega_rate_max`` (the firmware's limit on the commanded
  turn-rate change) is fixed at `SMOOTHNESS_OMEGA_RATE_MAX` and written into every tuned file.
* **Tuning seeds** (default 1000–1003, disturbance ``all``, both paths) are disjoint from the
  evaluation seeds (1..N).
* **Cost** (lower is better), the mean over the tuning runs of::

      J = RMS position error vs odometry [cm]
          + 0.5 x cross-track overshoot [cm]
          + 0.1 x RMS of d(omega_cmd)/dt [rad/s^2]

  and 1000 for a run that does not finish. Odometry, not ground truth: a robot cannot measure
  the truth either, so tuning on it would be unfair to the robot's own procedure.
* **Optimiser**: `scipy.optimize.minimize` with ``method="Nelder-Mead"`` on the gains
  normalised to their bounds (`BOUNDS`, clipped), from the firmware defaults, at most
  ``budget`` cost evaluations. The simulator is deterministic, so the result is reproducible.
"""

from __future__ import annotations

import json
import math
import re
import tempfile
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import numpy.typing as npt

from fuzzydrive.client.params import lookup, to_physical, to_wire, write_param_file
from fuzzydrive.experiment.runner import ExecutorFactory, RunSpec, default_executor, run_many
from fuzzydrive.experiment.scenarios import Scenario
from fuzzydrive.progress import progress_bar

#: Gains tuned per controller.
TUNED: dict[str, tuple[str, ...]] = {
    "pid": ("kp_base", "ki_base", "kd_base", "kx_along"),
    "hybrid": ("kp_base", "ki_base", "kd_base", "kx_along"),
    "flc": ("kp_base", "kd_base", "kx_along"),
}
#: Search bounds in physical units: the firmware's own parameter ranges (messages.toml), except
#: kp_base >= 0.2 rad/s (a zero proportional gain cannot close the 22 cm offset).
BOUNDS: dict[str, tuple[float, float]] = {
    "kp_base": (0.2, 8.0),
    "ki_base": (0.0, 8.0),
    "kd_base": (0.0, 8.0),
    "kx_along": (0.0, 10.0),
}
#: The common smoothness limit [mrad/s^2 on the wire] = the firmware default, 20 rad/s^2.
SMOOTHNESS_OMEGA_RATE_MAX = int(lookup("omega_rate_max").default)
DEFAULT_TUNING_SEEDS = (1000, 1001, 1002, 1003)
DEFAULT_TUNING_DISTURBANCE = "all"
W_OVERSHOOT = 0.5
W_EFFORT = 0.1
FAILED_RUN_COST = 1000.0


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
    """The firmware defaults of the tuned gains (wire units)."""
    return {n: int(lookup(n).default) for n in TUNED[controller]}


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
            "file": str(self.file) if self.file else None,
        }


class CostFunction:
    """J(gains) over the tuning runs, evaluated through an executor, memoised."""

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
    ) -> None:
        self.controller = controller
        self.robot = robot  # a simulator robot file (None: the paper's robot)
        self.scenarios = scenarios
        self.seeds = seeds
        self.disturbance = disturbance
        self.jobs = jobs
        self.executor = executor
        self.log_dir = log_dir
        self.cache: dict[tuple[tuple[str, int], ...], float] = {}
        self.evaluations = 0
        self.last_failures: list[str] = []  # what went wrong in the last evaluation's runs

    def params(self, gains: dict[str, int]) -> tuple[tuple[str, int], ...]:
        p = dict(gains)
        p["omega_rate_max"] = SMOOTHNESS_OMEGA_RATE_MAX
        return tuple(sorted(p.items()))

    def __call__(self, gains: dict[str, int]) -> float:
        key = self.params(gains)
        if key in self.cache:
            return self.cache[key]
        self.evaluations += 1
        specs = [
            RunSpec(
                scenario=sc,
                controller=self.controller,
                seed=s,
                disturbance=self.disturbance,
                log_path=self.log_dir / f"{self.controller}_{sc.name}_{s}.csv",
                params=key,
                gains="tuning",
                robot=self.robot,
            )
            for sc in self.scenarios
            for s in self.seeds
        ]
        res = run_many(specs, jobs=self.jobs, executor=self.executor)
        self.last_failures = [
            f"{r.spec.scenario.name} seed {r.spec.seed}: {r.error or r.outcome}"
            for r in res
            if not r.ok
        ]
        cost = float(np.mean([run_cost(r.metrics, r.ok) for r in res]))
        self.cache[key] = cost
        return cost


def _to_gains(names: tuple[str, ...], u: npt.NDArray[np.float64]) -> dict[str, int]:
    out: dict[str, int] = {}
    for n, ui in zip(names, np.clip(u, 0.0, 1.0), strict=True):
        lo, hi = BOUNDS[n]
        out[n] = to_wire(lookup(n), lo + float(ui) * (hi - lo))
    return out


def _to_unit(names: tuple[str, ...], gains: dict[str, int]) -> npt.NDArray[np.float64]:
    u = []
    for n in names:
        lo, hi = BOUNDS[n]
        phys = float(to_physical(lookup(n), gains[n]))
        u.append((phys - lo) / (hi - lo))
    return np.clip(np.array(u, dtype=np.float64), 0.0, 1.0)


def tune_controller(
    controller: str,
    scenarios: list[Scenario],
    seeds: list[int],
    budget: int,
    *,
    disturbance: str = DEFAULT_TUNING_DISTURBANCE,
    jobs: int = 1,
    executor: Executor | None = None,
    progress: TextIO | None = None,
    robot: str | None = None,
) -> TuneResult:
    """Tune one controller's base gains (Nelder-Mead, at most ``budget`` cost evaluations).

    Returns
    -------
    TuneResult
        Before/after gains and costs; ``cost_after <= cost_before`` by construction (the
        starting point is evaluated first and kept when nothing better is found).
    """
    # scipy here only when used (its submodules add ~0.3 s to every command's start-up)
    from scipy.optimize import minimize  # noqa: PLC0415

    names = TUNED[controller]
    start = default_gains(controller)
    with tempfile.TemporaryDirectory(prefix="fd-tune-") as tmp:
        f = CostFunction(
            controller, scenarios, seeds, disturbance, jobs, executor, Path(tmp), robot
        )
        cost0 = f(start)
        if f.last_failures:  # the firmware defaults must run: else the setup is broken
            raise RuntimeError(
                f"tuning {controller}: {len(f.last_failures)} of the defaults' tuning runs failed "
                f"(first: {f.last_failures[0].splitlines()[0]}); nothing to tune from"
            )
        best = [cost0, start]
        bar = progress_bar(budget, f"tune {controller}", progress, unit="evaluation")
        bar.update(1)
        bar.set_postfix_str(f"J {cost0:.3f} (defaults)", refresh=False)

        def obj(u: npt.NDArray[np.float64]) -> float:
            g = _to_gains(names, u)
            evaluated = f.evaluations
            c = f(g)
            bar.update(f.evaluations - evaluated)  # a cached point costs nothing
            if c < best[0]:  # type: ignore[operator]
                best[0], best[1] = c, g
                txt = ", ".join(f"{k}={to_physical(lookup(k), v)}" for k, v in g.items())
                bar.set_postfix_str(f"best J {c:.3f} at {txt}", refresh=False)
            return c

        u0 = _to_unit(names, start)
        dim = len(names)
        simplex = np.vstack([u0] + [np.clip(u0 + 0.15 * np.eye(dim)[i], 0, 1) for i in range(dim)])
        for i in range(1, dim + 1):  # a vertex stuck on a bound would make the simplex flat
            if np.allclose(simplex[i], u0):
                simplex[i] = np.clip(u0 - 0.15 * np.eye(dim)[i - 1], 0, 1)
        if budget > 1:
            minimize(
                obj,
                u0,
                method="Nelder-Mead",
                bounds=[(0.0, 1.0)] * dim,
                options={
                    "maxfev": budget - 1,
                    "initial_simplex": simplex,
                    "xatol": 1e-3,
                    "fatol": 1e-3,
                },
            )
        evaluations = f.evaluations
        bar.close()
    cost_best = float(best[0])  # type: ignore[arg-type]
    gains_best: dict[str, int] = best[1]  # type: ignore[assignment]
    return TuneResult(controller, start, gains_best, cost0, cost_best, evaluations)


def tune_all(
    controllers: list[str],
    scenarios: list[Scenario],
    seeds: list[int],
    budget: int,
    out_dir: Path,
    *,
    disturbance: str = DEFAULT_TUNING_DISTURBANCE,
    jobs: int = 1,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    command: str = "",
    robot: str | None = None,
) -> list[TuneResult]:
    """Tune each controller and write ``out_dir/tuned_<controller>.toml`` and a summary.

    The summary is ``out_dir/tune_summary.json`` and ``tune_summary.md`` (cost before/after,
    gains, seeds, budget, the cost's definition).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    ex = (executor_factory or default_executor)(jobs) if jobs > 1 else None
    results: list[TuneResult] = []
    try:
        for c in controllers:
            if progress is not None:
                print(f"fuzzydrive: tuning {c} ({budget} evaluations max)", file=progress)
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
            )
            params = dict(r.after)
            params["omega_rate_max"] = SMOOTHNESS_OMEGA_RATE_MAX
            path = out_dir / f"tuned_{c}.toml"
            header = (
                f"GENERATED by `fuzzydrive tune` ({command or 'see docs/experiments.md'}).\n"
                f"Do not edit: re-run the tuner. Controller {c}; tuning seeds "
                f"{seeds_text(seeds)} ({disturbance}); scenarios "
                f"{', '.join(s.name for s in scenarios)}; budget {budget}, "
                f"{r.evaluations} evaluations.\n"
                f"Cost J (mean over runs of RMS odometry error [cm] + {W_OVERSHOOT} x overshoot "
                f"[cm] + {W_EFFORT} x RMS d(omega)/dt [rad/s^2]): {r.cost_before:.3f} with the "
                f"defaults -> {r.cost_after:.3f}.\n"
                f"omega_rate_max is the common smoothness limit (identical for every controller)."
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
        "scenarios": [s.describe() for s in scenarios],
        "budget": budget,
        "omega_rate_max_mrad_s2": SMOOTHNESS_OMEGA_RATE_MAX,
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
        + "; ".join(s.describe() for s in scenarios)
        + f". Budget {budget} cost evaluations per controller. Common smoothness limit "
        f"omega_rate_max = {SMOOTHNESS_OMEGA_RATE_MAX / 1000:g} rad/s².",
        "",
        f"Cost J = mean over runs of RMS odometry position error [cm] + {W_OVERSHOOT} × "
        f"cross-track overshoot [cm] + {W_EFFORT} × RMS dω/dt [rad/s²].",
        "",
        "| controller | J defaults | J tuned | evaluations | tuned gains |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        g = ", ".join(f"{k} {to_physical(lookup(k), v)}" for k, v in r.after.items())
        lines.append(
            f"| {r.controller} | {r.cost_before:.3f} | {r.cost_after:.3f} | {r.evaluations} | {g} |"
        )
    (out_dir / "tune_summary.md").write_text("\n".join(lines) + "\n")
    return results

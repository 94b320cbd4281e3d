"""The experiment as a function: plan the runs, run them, aggregate (used by the CLI and demo)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fuzzydrive.experiment.aggregate import Aggregate, aggregate
from fuzzydrive.experiment.metrics import DEFAULT_BAND_M
from fuzzydrive.experiment.runner import (
    ExecutorFactory,
    RunResult,
    RunSpec,
    print_failures,
    run_many,
)
from fuzzydrive.experiment.scenarios import SCENARIO_SETS, Scenario

#: Simulator overrides of every experiment run: the tyres' friction limit on (the plant's
#: traction model is off by default; docs/simulator.md "Traction").
TRACTION_ON: tuple[str, ...] = ("traction.enabled=true",)


@dataclass
class Plan:
    """What to run.

    Attributes
    ----------
    scenarios : list of Scenario
    controllers : list of str
    disturbances : list of str
        Simulator presets (ignored with ``port``: one ``real`` condition).
    seeds : list of int
        Evaluation seeds (on a robot: repetition numbers).
    gain_sets : dict
        Label -> {controller: parameters (name, wire)}; e.g. ``{"default": {}, "tuned":
        {"pid": (...), ...}}``. A controller missing from a set runs with the defaults.
    log_dir : Path
        Where the run logs go.
    port : str or None
        A real robot's port (None: the simulator).
    robot : str or None
        Simulator robot file.
    band_m : float
        Settling band [m].
    engine : str
        Simulator engine: ``sil`` (host-built core) or ``avr`` (the ELF ``elf`` in simavr).
    elf : str or None
        Firmware ELF of the ``avr`` engine.
    constraints : tuple of (name, wire)
        Parameters applied to every controller after its own (the common smoothness limits,
        `fuzzydrive_sim.robot.traction_limits`), so that no gain set can loosen them.
    variation : callable or None
        ``seed -> overrides``: the robot of each seed (`scenarios.robot_variation`).
    scenario_set : str
        The `scenarios.SCENARIO_SETS` name this plan runs (for the report).
    sim_overrides : tuple of str
        Simulator overrides of every run, before the variation's (default `TRACTION_ON`;
        ignored on a real robot).
    """

    scenarios: list[Scenario]
    controllers: list[str]
    disturbances: list[str]
    seeds: list[int]
    log_dir: Path
    gain_sets: dict[str, dict[str, tuple[tuple[str, int], ...]]] = field(
        default_factory=lambda: {"default": {}}
    )
    port: str | None = None
    robot: str | None = None
    band_m: float = DEFAULT_BAND_M
    engine: str = "sil"
    elf: str | None = None
    constraints: tuple[tuple[str, int], ...] = ()
    variation: Callable[[int], tuple[str, ...]] | None = None
    scenario_set: str = "paper"
    sim_overrides: tuple[str, ...] = TRACTION_ON

    def specs(self) -> list[RunSpec]:
        """Every run; on a robot ordered seed by seed so one repetition is a block."""
        dists = ["real"] if self.port else self.disturbances
        out: list[RunSpec] = []
        for g, per in self.gain_sets.items():
            for seed in self.seeds:
                ov = () if self.port else self.sim_overrides
                if self.variation and not self.port:
                    ov += self.variation(seed)
                for sc in self.scenarios:
                    for d in dists:
                        for c in self.controllers:
                            out.append(
                                RunSpec(
                                    scenario=sc,
                                    controller=c,
                                    seed=seed,
                                    disturbance=d,
                                    log_path=self.log_dir / g / sc.key / d / f"{c}_seed{seed}.csv",
                                    params=with_common(per.get(c, ()), self.constraints),
                                    gains=g,
                                    port=self.port,
                                    robot=self.robot,
                                    band_m=self.band_m,
                                    engine=self.engine,
                                    elf=self.elf,
                                    overrides=ov,
                                )
                            )
        return out

    def config(self, command: str = "") -> dict[str, Any]:
        many = self.scenario_set != "paper"  # the other sets say what they are by name
        return {
            "command": command,
            "scenario_sets": {self.scenario_set: _set_description(self.scenario_set, self)},
            "scenarios": [] if many else [s.describe() for s in self.scenarios],
            "start_offset_m": [] if many else [s.start_offset_m for s in self.scenarios],
            "controllers": self.controllers,
            "disturbances": ["real"] if self.port else self.disturbances,
            "seeds": self.seeds,
            "gain_sets": {
                g: {c: dict(p) for c, p in per.items()} for g, per in self.gain_sets.items()
            },
            "port": self.port
            or (
                f"processor in the loop (simavr://, {self.elf or 'build/firmware/firmware.elf'}, "
                "speed=max)"
                if self.engine == "avr"
                else "simulator (sim://, speed=max)"
            ),
            "engine": "robot" if self.port else self.engine,
            "band_m": self.band_m,
            "constraints": dict(self.constraints),
            "sim_overrides": [] if self.port else list(self.sim_overrides),
        }


def with_common(
    own: tuple[tuple[str, int], ...], common: tuple[tuple[str, int], ...]
) -> tuple[tuple[str, int], ...]:
    """A controller's own parameters with the common ones (constraints) taking precedence."""
    names = {k for k, _ in common}
    return tuple((k, v) for k, v in own if k not in names) + common


def _set_description(name: str, plan: Plan) -> str:
    known = SCENARIO_SETS.get(name)
    what = known.description if known else name
    return f"{what}; {len(plan.scenarios)} scenario(s), seeds {plan.seeds[0]}-{plan.seeds[-1]}"


def merged_config(plans: list[Plan], command: str = "") -> dict[str, Any]:
    """One configuration for several plans (the union of their sets, scenarios and seeds)."""
    if not plans:  # e.g. only the pose scenario, which runs beside the plans
        return {"command": command, "scenario_sets": {}, "scenarios": [], "seeds": []}
    cfg = plans[0].config(command)
    for p in plans[1:]:
        c = p.config(command)
        cfg["scenario_sets"].update(c["scenario_sets"])
        cfg["scenarios"] += c["scenarios"]
        cfg["start_offset_m"] += c["start_offset_m"]
        cfg["disturbances"] = list(dict.fromkeys(cfg["disturbances"] + c["disturbances"]))
        cfg["seeds"] = sorted(set(cfg["seeds"]) | set(c["seeds"]))
    return cfg


def run_experiment(
    plan: Plan | list[Plan],
    *,
    jobs: int = 1,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    before_each: Any = None,
    command: str = "",
) -> tuple[Aggregate, list[RunResult]]:
    """Run the plan(s) in one batch and aggregate them (`aggregate.aggregate`)."""
    plans = plan if isinstance(plan, list) else [plan]
    specs = [s for p in plans for s in p.specs()]
    results = run_many(
        specs,
        jobs=jobs,
        executor_factory=executor_factory,
        progress=progress,
        before_each=before_each,
    )
    if progress is not None:
        print_failures(results, progress)
    return aggregate(results, merged_config(plans, command)), results

"""The experiment as a function: plan the runs, run them, aggregate (used by the CLI and demo)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fuzzydrive.experiment.aggregate import aggregate
from fuzzydrive.experiment.metrics import DEFAULT_BAND_M
from fuzzydrive.experiment.runner import (
    ExecutorFactory,
    RunResult,
    RunSpec,
    print_failures,
    run_many,
)
from fuzzydrive.experiment.scenarios import Scenario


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

    def specs(self) -> list[RunSpec]:
        """Every run; on a robot ordered seed by seed so one repetition is a block."""
        dists = ["real"] if self.port else self.disturbances
        out: list[RunSpec] = []
        for g, per in self.gain_sets.items():
            for seed in self.seeds:
                for sc in self.scenarios:
                    for d in dists:
                        for c in self.controllers:
                            out.append(
                                RunSpec(
                                    scenario=sc,
                                    controller=c,
                                    seed=seed,
                                    disturbance=d,
                                    log_path=self.log_dir / g / sc.name / d / f"{c}_seed{seed}.csv",
                                    params=per.get(c, ()),
                                    gains=g,
                                    port=self.port,
                                    robot=self.robot,
                                    band_m=self.band_m,
                                    engine=self.engine,
                                    elf=self.elf,
                                )
                            )
        return out

    def config(self, command: str = "") -> dict[str, Any]:
        return {
            "command": command,
            "scenarios": [s.describe() for s in self.scenarios],
            "start_offset_m": [s.start_offset_m for s in self.scenarios],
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
        }


def run_experiment(
    plan: Plan,
    *,
    jobs: int = 1,
    executor_factory: ExecutorFactory | None = None,
    progress: TextIO | None = None,
    before_each: Any = None,
    command: str = "",
) -> tuple[dict[str, Any], list[RunResult]]:
    """Run the plan and aggregate it (`aggregate.aggregate`)."""
    specs = plan.specs()
    results = run_many(
        specs,
        jobs=jobs,
        executor_factory=executor_factory,
        progress=progress,
        before_each=before_each,
    )
    if progress is not None:
        print_failures(results, progress)
    return aggregate(results, plan.config(command)), results

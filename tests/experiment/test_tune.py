"""The tuner: wide bounds, differential evolution in batches then a local refinement, near-bound
warnings, progress."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.client.params import lookup, read_param_file, to_physical, to_wire
from fuzzydrive.experiment import tune
from fuzzydrive.experiment.cli import main
from fuzzydrive.experiment.scenarios import Scenario, make_scenarios
from fuzzydrive.experiment.tune import (
    BOUNDS,
    TUNED,
    TUNING_SCENARIOS,
    CostFunction,
    constraint_params,
    default_gains,
    near_bounds,
    search,
)


def test_tuning_scenarios_are_t1_to_t4_and_not_an_evaluation_cell() -> None:
    got = [
        (s.name, s.speed_m_s, s.offset_y_m, round(math.degrees(s.offset_heading_rad)))
        for s in TUNING_SCENARIOS
    ]
    assert got == [
        ("circle", 0.3, -0.5, 0),
        ("circle", 0.1, -0.25, 45),
        ("line", 0.4, -0.75, 0),
        ("line", 0.2, 0.0, 90),
    ]
    assert not set(make_scenarios("all")) & set(TUNING_SCENARIOS)  # the paper's 0.22 m cells
    assert tune.DEFAULT_TUNING_SEEDS == (1000, 1001)


def test_bounds_are_wide_and_every_default_is_inside() -> None:
    assert BOUNDS["kp_base"] == (0.2, 30.0)
    assert BOUNDS["ki_base"] == BOUNDS["kd_base"] == (0.0, 30.0)
    assert BOUNDS["kx_along"] == (0.0, 20.0)
    assert set(TUNED["flc"]) >= {"e_max", "edot_max"} and "ki_base" not in TUNED["flc"]
    assert set(TUNED["hybrid"]) >= {"e_max", "edot_max", "ki_base"}
    assert TUNED["pid"] == TUNED["hybrid"]  # the same parameters: PID's ē, ē' saturate too
    for c, names in TUNED.items():
        for n, w in default_gains(c).items():
            lo, hi = BOUNDS[n]
            assert lo < to_physical(lookup(n), w) < hi, (c, n)
        for n in names:  # the firmware takes every value of the search range
            for b in BOUNDS[n]:
                to_wire(lookup(n), b)
    assert constraint_params(None) == {"accel_max": 2354, "omega_rate_max": 25959}


def test_near_bounds_names_the_side_and_explains_a_zero_gain() -> None:
    w = {n: to_wire(lookup(n), v) for n, v in {"kp_base": 29.6, "ki_base": 0.0}.items()}
    w["kd_base"] = to_wire(lookup("kd_base"), 15.0)
    w["e_max"] = to_wire(lookup("e_max"), 0.06)  # 0.01 m above 0.05 of a 1.45 m range
    got = {(i["param"], i["side"]): i for i in near_bounds(w)}
    assert set(got) == {("kp_base", "upper"), ("ki_base", "lower"), ("e_max", "lower")}
    assert "cannot be negative" in got["ki_base", "lower"]["note"]
    assert "widen BOUNDS" in got["kp_base", "upper"]["note"]
    assert "widen BOUNDS" in got["e_max", "lower"]["note"]
    assert near_bounds({"kp_base": to_wire(lookup("kp_base"), 29.3)}) == []


class Bowl(CostFunction):
    """An analytic J (a bowl in the unit cube) instead of runs: the optimiser alone."""

    def __init__(self, names: tuple[str, ...], centre: np.ndarray) -> None:
        super().__init__("hybrid", [], [], "all", 1, None, Path("/nonexistent"))
        self.names = names
        self.centre = centre
        self.batches: list[int] = []
        self.order: list[dict[str, int]] = []

    def many(self, points: list[dict[str, int]]) -> list[float]:
        self.batches.append(len(points))
        out = []
        for g in points:
            u = np.array(
                [
                    (float(to_physical(lookup(n), g[n])) - BOUNDS[n][0])
                    / (BOUNDS[n][1] - BOUNDS[n][0])
                    for n in self.names
                ]
            )
            key = self.params(g)
            if key not in self.cache:
                self.order.append(g)
                self.cache[key] = float(np.sum((u - self.centre) ** 2))
                self.evaluations += 1
                if self.best is None or self.cache[key] < self.best[0]:
                    self.best = (self.cache[key], dict(g))
            out.append(self.cache[key])
        return out


def _bowl_search(budget: int, **kw: object) -> Bowl:
    names = TUNED["hybrid"]
    f = Bowl(names, BOWL_CENTRE)
    search(f, names, default_gains("hybrid"), budget, population=20, **kw)  # type: ignore[arg-type]
    return f


BOWL_CENTRE = np.array([0.6, 0.1, 0.4, 0.3, 0.5, 0.7])


def test_differential_evolution_batches_whole_generations_then_a_local_refinement() -> None:
    f = _bowl_search(200)
    assert f.order[0] == default_gains("hybrid")  # the defaults are in the first population
    de_batches = round(tune.DE_SHARE * 200) // 20  # the first population and its generations
    assert f.batches[:de_batches] == [20] * de_batches  # one call per generation
    # then the local phase: its first simplex (the best point and one step per axis) at once
    assert f.batches[de_batches] == len(TUNED["hybrid"]) + 1
    assert all(b == 1 for b in f.batches[de_batches + 1 :])  # Nelder-Mead: one point a call
    assert f.evaluations <= 200
    assert f.best is not None and f.best[0] <= f.cache[f.params(default_gains("hybrid"))]
    g = _bowl_search(200)  # seeded: the same points in the same order
    assert g.order == f.order and g.best == f.best


def test_the_local_refinement_beats_differential_evolution_alone_on_the_same_budget() -> None:
    de = _bowl_search(200, de_share=None)
    assert de.batches == [20] * 10  # DE alone: the whole budget in generations
    both = _bowl_search(200)
    assert de.best is not None and both.best is not None
    assert both.best[0] < 1e-3 < de.best[0]  # at the bowl's centre, to the wire's resolution
    # the refinement starts from DE's best of its share of the budget: never worse than that
    half = _bowl_search(round(tune.DE_SHARE * 200), de_share=None)
    assert half.best is not None and both.best[0] <= half.best[0]


def test_the_local_refinement_stops_at_the_budget() -> None:
    for budget in (47, 61, 83):  # budgets the refinement cannot converge within
        f = _bowl_search(budget)
        assert f.evaluations == budget, budget


def test_a_budget_below_two_populations_is_a_seeded_random_search() -> None:
    names = TUNED["pid"]
    f = Bowl(names, np.full(len(names), 0.5))
    search(f, names, default_gains("pid"), 7, population=20)
    assert f.batches == [7] and f.evaluations == 7
    assert f.order[0] == default_gains("pid")


SHORT_LINE = [Scenario("line", speed_m_s=0.5, length_m=0.8, offset_y_m=-0.22, tail_s=0.1)]


@pytest.mark.slow
def test_a_value_near_a_bound_is_a_warning_in_stderr_banner_and_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # a search range whose top is the default (2 rad/s): a budget of 1 keeps the defaults
    monkeypatch.setitem(tune.BOUNDS, "kp_base", (0.2, 2.0))
    res = tune.tune_all(["pid"], SHORT_LINE, [1000], 1, tmp_path)
    # ki_base's default 0.5 rad/s² is within 2 % of 30 from zero: a physical bound, explained
    got = [(i["param"], i["side"]) for i in res[0].near_bound]
    assert got == [("kp_base", "upper"), ("ki_base", "lower")]
    err = capsys.readouterr().err
    assert "warning: tuned pid kp_base = 2 rad/s is within 2 % of its upper bound 2" in err
    banner = (tmp_path / "tuned_pid.toml").read_text()
    assert "# WARNING: tuned pid kp_base = 2 rad/s is within 2 % of its upper bound" in banner
    summary = json.loads((tmp_path / "tune_summary.json").read_text())
    nb, nb_ki = summary["controllers"][0]["near_bound"]
    assert nb["param"] == "kp_base" and nb["bound"] == 2.0
    assert "cannot be negative" in nb_ki["note"]
    assert "kp_base at its upper bound 2" in (tmp_path / "tune_summary.md").read_text()
    assert read_param_file(tmp_path / "tuned_pid.toml")["kp_base"] == 2000


@pytest.mark.slow
def test_tune_cli_shows_runs_elapsed_and_remaining_and_quiet_hides_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["tune", "--controllers", "flc", "--scenario", "line", "--speed", "0.5"]
    argv += ["--tuning-seeds", "1000", "--budget", "2", "-o", str(tmp_path)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "tune flc" in err and "2/2 [" in err, err  # runs done/total [elapsed<remaining
    assert "<00:00" in err, err
    assert main([*argv, "--quiet"]) == 0
    assert "tune flc" not in capsys.readouterr().err
    vals = read_param_file(tmp_path / "tuned_flc.toml")
    assert {"e_max", "edot_max", "kp_base", "kd_base", "kx_along"} <= set(vals)


@pytest.mark.slow
def test_experiment_cli_shows_runs_elapsed_and_remaining_and_quiet_hides_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["experiment", "--scenario", "line", "--controllers", "pid,flc", "--seeds", "2"]
    argv += ["--speed", "0.5", "--disturbance", "nominal", "--logs", str(tmp_path), "--jobs", "2"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "runs: 100%" in err and "4/4 [" in err and "<00:00" in err, err
    assert main([*argv, "-q"]) == 0
    assert "runs:" not in capsys.readouterr().err

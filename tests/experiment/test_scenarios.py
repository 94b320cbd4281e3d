"""Scenario sets: the envelope grid, the varied robots, the registry, and their report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from fuzzydrive.experiment.cli import main, scenario_plans
from fuzzydrive.experiment.core import Plan, run_experiment
from fuzzydrive.experiment.report import write_report
from fuzzydrive.experiment.scenarios import (
    ENVELOPE_SEEDS,
    SCENARIO_SETS,
    TUNING_CELLS,
    VARIATION_RANGES,
    Cell,
    Scenario,
    cell_of,
    envelope_cells,
    robot_variation,
    scenario_set_of,
    varied_scenarios,
)
from fuzzydrive_sim.robot import robot_params


def test_envelope_grid_holds_the_tuning_cells_out() -> None:
    every = envelope_cells(include_tuning=True)
    assert len(every) == 2 * 5 * 5 * 3 == len(set(every))
    held = set(TUNING_CELLS.values())
    assert held <= set(every)
    cells = envelope_cells()
    assert len(cells) == 150 - 4 and not held & set(cells)
    # each cell's scenario starts where the cell says and files its runs under its own key
    keys = {c.scenario().key for c in cells}
    assert len(keys) == len(cells)
    for c in cells:
        sc = c.scenario()
        assert cell_of(sc) == c and scenario_set_of(sc.key) == "envelope"
        assert sc.offset_y_m == -c.offset_m  # to the right of the path
        assert math.degrees(sc.offset_heading_rad) == pytest.approx(c.heading_deg)
    # the tuning cells are the shared ones
    assert TUNING_CELLS["T1"] == Cell("circle", 0.3, 0.5, 0)
    assert TUNING_CELLS["T4"] == Cell("line", 0.2, 0.0, 90)
    # a line long enough to join from 1 m off
    assert Cell("line", 0.3, 1.0, 0).scenario().length_m == pytest.approx(4.0)


def test_the_papers_scenarios_are_unchanged() -> None:
    sc = Scenario("circle")
    assert (sc.key, sc.offset_y_m, sc.speed_m_s, sc.label) == ("circle", -0.22, 0.2, "")
    assert scenario_set_of(sc.key) == "paper"


def test_varied_robots_are_seeded_in_range_and_valid() -> None:
    a, b = robot_variation(7), robot_variation(7)
    assert a == b and a != robot_variation(8)
    for text in a:
        key, value = text.split("=")
        lo, hi = VARIATION_RANGES[key]
        assert lo <= float(value) <= hi
    # every drawn robot is a valid robot file under the varied set's preset
    for seed in range(1, 31):
        p = robot_params(None, "all", seed, robot_variation(seed))
        assert 0.04 <= p.motor.tau_s <= 0.10 and 0.4 <= p.traction.mu <= 0.9
    assert {s.key for s in varied_scenarios()} == {"varied-circle", "varied-line"}


def test_scenario_option_selects_sets() -> None:
    assert [n for n, _ in scenario_plans("all", 0.2, 0.22)] == list(SCENARIO_SETS)
    ((name, scs),) = scenario_plans("line", 0.3, 0.1)
    assert name == "paper" and [(s.name, s.speed_m_s, s.offset_y_m) for s in scs] == [
        ("line", 0.3, -0.1)
    ]
    assert [n for n, _ in scenario_plans("varied,paper", 0.2, 0.22)] == ["paper", "varied"]
    assert len(dict(scenario_plans("envelope", 0.2, 0.22))["envelope"]) == 146
    assert SCENARIO_SETS["envelope"].max_seeds == ENVELOPE_SEEDS


def test_bad_scenario_is_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["experiment", "--scenario", "square", "--seeds", "1"]) == 2
    assert "unknown scenario 'square'" in capsys.readouterr().err


def test_envelope_and_varied_report(tmp_path: Path) -> None:
    """Two envelope cells and the varied robots, two seeds: paired cells, the conclusion per
    set naming its metrics, the heat-maps and the violins."""
    env = [Cell("line", 0.5, 0.25, 0).scenario(), Cell("line", 0.5, 0.0, 45).scenario()]
    short = [Scenario("line", speed_m_s=0.5, length_m=1.0, label="varied-line")]
    limits = (("accel_max", 2354), ("omega_rate_max", 25959))
    plans = [
        Plan(env, ["pid", "hybrid"], ["all"], [1, 2], tmp_path / "logs", constraints=limits,
             scenario_set="envelope"),
        Plan(short, ["pid", "flc", "hybrid"], ["all"], [1, 2], tmp_path / "logs",
             constraints=limits, variation=robot_variation, scenario_set="varied"),
    ]  # fmt: skip
    agg, results = run_experiment(plans, jobs=2, progress=None)
    assert agg.failed_runs == 0 and agg.runs == 2 * 2 * 2 + 3 * 2
    # the robot variation reached the run, the common limits were applied last
    r = next(r for r in results if r.spec.scenario.key == "varied-line")
    assert r.spec.overrides == ("traction.enabled=true", *robot_variation(r.spec.seed))
    assert "set=motor.tau_s" in r.spec.url
    assert r.spec.params[-2:] == limits
    assert all(s.spec.overrides[0] == "traction.enabled=true" for s in results)
    assert "robot_overrides=traction.enabled=true,motor.tau_s=" in r.spec.log_path.read_text()
    assert {c.scenario_set for c in agg.cells} == {"envelope", "varied"}
    text = " ".join(agg.conclusion)
    assert "The envelope — resting on the transient" in text
    assert "Varied robots — resting on" in text
    assert agg.pair("default", env[0].key, "all", "pid", "hybrid", "gt_iae_transient_cm_s")
    rep = write_report(agg, results, tmp_path / "report")
    figs = tmp_path / "report" / "figures"
    assert (figs / "envelope_gt_iae_transient_cm_s.png").is_file()
    assert (figs / "varied_violins.png").is_file()
    md = rep.read_text()
    assert "Transient and steady state: varied robots" in md
    back = json.loads((tmp_path / "report" / "results.json").read_text())
    assert back["config"]["constraints"] == dict(limits)


def test_cli_varied_set_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`--scenario varied` from the command line: its own disturbance, the common limits of
    the default robot, traction on, --json as before."""
    argv = ["experiment", "--scenario", "varied", "--controllers", "pid,hybrid", "--seeds", "1"]
    assert main([*argv, "--logs", str(tmp_path), "--json", "-q"]) == 0
    agg = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert agg["runs"] == 4 and agg["failed_runs"] == 0
    assert agg["config"]["disturbances"] == ["all"]
    assert agg["config"]["constraints"] == {"accel_max": 2354, "omega_rate_max": 25959}
    assert agg["config"]["sim_overrides"] == ["traction.enabled=true"]
    assert {c["scenario"] for c in agg["cells"]} == {"varied-circle", "varied-line"}

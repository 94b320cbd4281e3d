"""The pose scenario (experiment/pose.py) and RunSpec(pose_feedback=...)."""

from __future__ import annotations

import json
import urllib.parse
from pathlib import Path

import pytest

from fuzzydrive.errors import CliError
from fuzzydrive.experiment.pose import (
    POSE_GAINS,
    PoseCell,
    gain_label,
    pose_cells,
    pose_figure,
    pose_specs,
    pose_table,
    tuned_params,
)
from fuzzydrive.experiment.runner import CONTROLLERS, RunResult, RunSpec, run_one
from fuzzydrive.experiment.scenarios import Scenario


def test_the_controller_table_has_the_baselines() -> None:
    assert CONTROLLERS == ("pid", "flc", "hybrid", "kanayama", "alg2")


def test_runspec_pose_feedback_puts_a_camera_in_the_url(tmp_path: Path) -> None:
    sc = Scenario("line")
    off = RunSpec(sc, "pid", 1, "odobias", tmp_path / "a.csv")
    on = RunSpec(sc, "pid", 1, "odobias", tmp_path / "a.csv", pose_feedback=(10, 0.005, 0.075))
    assert "pose" not in urllib.parse.parse_qs(urllib.parse.urlsplit(off.url).query)
    q = urllib.parse.parse_qs(urllib.parse.urlsplit(on.url).query)
    assert q["pose"] == ["10,0.005,0.075"]


def test_specs_off_has_no_camera_on_has_camera_and_gain(tmp_path: Path) -> None:
    specs = pose_specs([1, 2], tmp_path, params={"pid": (("kp_base", 3000),)})
    assert len(specs) == len(POSE_GAINS) * 2 * 2 * 2 * len(CONTROLLERS)
    for s in specs:
        p = dict(s.params)
        assert (s.pose_feedback is None) == ("pose_gain" not in p)
        assert s.gains == gain_label(p.get("pose_gain", 0))
        assert s.disturbance in ("odobias", "all")
        if s.controller == "pid":
            assert p["kp_base"] == 3000
    assert len({s.log_path for s in specs}) == len(specs)


def test_tuned_params_skip_missing_files_and_the_mode(tmp_path: Path) -> None:
    (tmp_path / "tuned_pid.toml").write_text("kp_base = 3.5\ncontroller_mode = 0\n")
    got = tuned_params(tmp_path, ["pid", "kanayama"])
    assert set(got) == {"pid"}
    assert "controller_mode" not in dict(got["pid"])
    assert tuned_params(None, ["pid"]) == {}


def _result(spec: RunSpec, gt: float, effort: float) -> RunResult:
    m = {"gt_avg_error_cm": gt, "odo_avg_error_cm": 1.0, "gt_final_error_cm": gt,
         "omega_rate_rms": effort}  # fmt: skip
    return RunResult(spec, "done", metrics=m)


def test_cells_table_and_figure(tmp_path: Path) -> None:
    specs = pose_specs([1, 2], tmp_path, controllers=["pid"], gains=[0, 200],
                       disturbances=["odobias"], scenarios=[Scenario("circle")])  # fmt: skip
    results = [_result(s, 8.0 + s.seed if s.pose_feedback is None else 2.0, 1.5) for s in specs]
    cells = pose_cells(results)
    assert [(c.gain, c.runs, c.gt_avg_error_cm) for c in cells] == [(0.0, 2, 9.5), (0.2, 2, 2.0)]
    assert cells[0].gt_avg_error_sd == pytest.approx(0.7071, abs=1e-3)
    table = pose_table(cells)
    assert "| circle | odobias | pid | 9.50 ± 0.71 | 2.00 ± 0.00 |" in table
    fig = pose_figure(cells, tmp_path / "f.png")
    assert fig.stat().st_size > 10_000


def test_failed_runs_are_left_out() -> None:
    spec = pose_specs([1], Path("x"), controllers=["pid"], gains=[0])[0]
    assert pose_cells([RunResult(spec, "time limit", error="boom")]) == []
    assert isinstance(PoseCell("c", "d", "pid", 0, 1, 1, 0, 1, 1, 1), PoseCell)


@pytest.mark.slow
def test_pose_feedback_removes_the_odometry_bias(tmp_path: Path) -> None:
    """The point of the scenario: under a wrong wheel diameter the PID's true error falls
    when the camera's fixes are fused, and alg2 keeps its start offset either way."""
    sc = Scenario("circle")
    out = {}
    for c in ("pid", "alg2"):
        for g in (0, 200):
            (spec,) = pose_specs([1], tmp_path, controllers=[c], gains=[g],
                                 disturbances=["odobias"], scenarios=[sc])  # fmt: skip
            r = run_one(spec)
            assert r.ok, r.error
            out[c, g] = r.metrics["gt_avg_error_cm"]
    assert out["pid", 0] > 6.0 and out["pid", 200] < 0.4 * out["pid", 0]
    assert out["alg2", 0] > 15.0 and out["alg2", 200] > 15.0


@pytest.mark.slow
def test_experiment_scenario_pose_writes_its_section_and_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from fuzzydrive.cli import main

    argv = ["experiment", "--scenario", "pose", "--seeds", "1", "--controllers", "pid"]
    rc = main([*argv, "--jobs", "2", "--quiet", "--out", str(tmp_path / "r"), "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    cells = data["pose"]
    # 2 paths x 2 disturbances x (off + 3 gains), one controller
    assert len(cells) == 16 and {c["controller"] for c in cells} == {"pid"}
    report = (tmp_path / "r" / "report.md").read_text()
    assert "## Pose feedback" in report and "pose-pareto.png" in report
    assert (tmp_path / "r" / "figures" / "pose-pareto.png").is_file()
    # every run had the common traction limits and the tyres' slip model
    spec = pose_specs([1], tmp_path, controllers=["pid"], constraints=(("accel_max", 7),),
                      overrides=("traction.enabled=true",))[-1]  # fmt: skip
    assert ("accel_max", 7) in spec.params and spec.overrides == ("traction.enabled=true",)


@pytest.mark.slow
def test_the_report_has_the_baselines_and_alg2_keeps_the_offset(tmp_path: Path) -> None:
    from fuzzydrive.cli import main

    argv = ["experiment", "--scenario", "circle", "--seeds", "1", "--disturbance", "nominal"]
    rc = main([*argv, "--controllers", "pid,alg2", "--quiet", "--out", str(tmp_path)])
    assert rc == 0
    report = (tmp_path / "report.md").read_text()
    header = "| Path | Metric | PID | Alg. 2 | Alg. 2 − PID [95% CI] |"
    assert header in report
    table = report.split(header, 1)[1].splitlines()
    row = next(ln for ln in table if ln.startswith("| Circle (1 m) | Steady-state"))
    alg2_steady = float(row.split("|")[4].split()[0])
    assert alg2_steady > 15.0  # the 22 cm start offset stays: no outer lateral loop


def test_alg2_needs_no_tuned_file(tmp_path: Path) -> None:
    # alg2 has no outer loop, so `fuzzydrive tune` writes no file for it: a folder of tuned
    # files without one still runs it (on its defaults), and a tunable controller's missing
    # file is still an error
    from fuzzydrive.experiment.cli import _param_files

    (tmp_path / "tuned_pid.toml").write_text("kp_base = 3.0\n")
    assert _param_files(str(tmp_path), ["pid", "alg2"]) == {"pid": tmp_path / "tuned_pid.toml"}
    with pytest.raises(CliError, match=r"no tuned_hybrid\.toml"):
        _param_files(str(tmp_path), ["pid", "hybrid"])

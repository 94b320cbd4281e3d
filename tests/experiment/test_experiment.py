"""The experiment end to end in the simulator (short paths, 2 seeds), the tuner, the report."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from fuzzydrive.client.params import read_param_file
from fuzzydrive.experiment.cli import main
from fuzzydrive.experiment.core import Plan, run_experiment
from fuzzydrive.experiment.metrics import METRIC_NAMES
from fuzzydrive.experiment.report import json_clean, write_report
from fuzzydrive.experiment.runner import RunSpec, run_one
from fuzzydrive.experiment.scenarios import Scenario
from fuzzydrive.experiment.tune import constraint_params, tune_all, tune_controller
from fuzzydrive.session.logfile import read_log
from tests.waiting import rows_in, wait_until

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

OFFSET = 0.22
SHORT = [
    Scenario("circle", speed_m_s=0.5, radius_m=0.25, offset_y_m=-OFFSET, tail_s=0.1),
    Scenario("line", speed_m_s=0.5, length_m=1.0, offset_y_m=-OFFSET, tail_s=0.1),
]


def test_one_run_logs_and_scores(tmp_path: Path) -> None:
    spec = RunSpec(SHORT[1], "hybrid", 1, "all", tmp_path / "r.csv")
    r = run_one(spec)
    assert r.ok, r.error
    cols, meta = read_log(spec.log_path)
    assert meta.has_ground_truth
    assert "controller=hybrid" in meta.header["experiment"]
    assert r.metrics["odo_avg_error_cm"] is not None
    assert r.metrics["gt_avg_error_cm"] is not None
    if OFFSET:
        running = cols["traj_state"] == 1
        # the path starts 22 cm to the robot's right: cross-track error -220 mm at the start
        assert cols["e_y_mm"][running][0] == pytest.approx(-220, abs=3)


def test_experiment_two_seeds_every_field(tmp_path: Path) -> None:
    plan = Plan(SHORT, ["pid", "flc", "hybrid"], ["nominal", "all"], [1, 2], tmp_path / "logs")
    agg, results = run_experiment(plan, jobs=2, progress=None)
    assert agg.runs == 24 and agg.failed_runs == 0
    assert len(agg.cells) == 2 * 2 * 3
    for cell in agg.cells:
        for m in METRIC_NAMES:
            for src in ("odo", "gt"):
                s = cell.metrics[f"{src}_{m}"]
                assert s.n + s.n_missing == 2
        assert {"overshoot_cm", "omega_rate_rms", "duration_s"} <= set(cell.metrics)
    pairs = {(p.scenario, p.disturbance, p.a, p.b, p.metric) for p in agg.paired}
    assert ("circle", "all", "pid", "hybrid", "odo_avg_error_cm") in pairs
    assert ("line", "nominal", "pid", "flc", "gt_avg_error_cm") in pairs
    assert ("line", "all", "flc", "hybrid", "gt_iae_transient_cm_s") in pairs
    assert all(v.exec_us_mean is None for v in agg.exec_time.values())
    assert agg.conclusion and "composite" in agg.conclusion[0]
    assert any("cases" in c for c in agg.conclusion)
    # --json prints it as strict JSON (a standard parser, not Python's NaN extension)
    text = json.dumps(json_clean(agg.to_json()), allow_nan=False)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert back["runs"] == 24 and len(back["cells"]) == len(agg.cells)
    assert {"gains", "scenario", "disturbance", "controller", "metrics"} <= set(back["cells"][0])
    rep = write_report(agg, results, tmp_path / "report")
    text = rep.read_text()
    assert "paper PID" in text and "Conclusion" in text
    assert list((tmp_path / "report" / "figures").glob("trajectories_*.png"))
    assert list((tmp_path / "report" / "figures").glob("hybrid_gains_*.png"))


def test_cli_json_last_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "experiment",
            "--scenario",
            "line",
            "--speed",
            "0.5",
            "--controllers",
            "pid,hybrid",
            "--disturbance",
            "nominal",
            "--seeds",
            "2",
            "--logs",
            str(tmp_path),
            "--json",
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out.strip().splitlines()
    agg = json.loads(out[-1])
    assert agg["runs"] == 4
    assert "paper PID" in "\n".join(out)
    assert "n/a" in "\n".join(out)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("all", ["all"]),  # the preset, not every disturbance
        ("nominal,all", ["nominal", "all"]),  # the default
        ("every", ["nominal", "slip", "odobias", "all"]),
        ("slip, slip,odobias", ["slip", "odobias"]),
    ],
)
def test_disturbance_all_is_the_preset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, expected: list[str]
) -> None:
    from fuzzydrive.experiment.cli import parse_disturbances

    assert parse_disturbances(text) == expected
    if text == "all":
        argv = ["experiment", "--scenario", "line", "--speed", "0.5", "--controllers", "pid"]
        argv += ["--disturbance", text, "--seeds", "1", "--logs", str(tmp_path), "--json"]
        assert main(argv) == 0
        agg = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert agg["config"]["disturbances"] == ["all"]
        assert agg["runs"] == 1


def test_tune_tiny_budget_improves_or_keeps_and_writes_loadable_file(tmp_path: Path) -> None:
    sc = [replace(SHORT[1], length_m=0.8)]
    r = tune_controller("pid", sc, [1000], budget=4)
    assert r.evaluations <= 4
    assert r.cost_after <= r.cost_before
    assert math.isfinite(r.cost_after)
    res = tune_all(["flc"], sc, [1000], 3, tmp_path, progress=None)
    f = tmp_path / "tuned_flc.toml"
    assert res[0].file == f
    vals = read_param_file(f)
    for k, v in constraint_params(None).items():  # the tyres' limits, the same for all
        assert vals[k] == v
    assert {"kp_base", "kd_base", "kx_along"} <= set(vals)
    assert "GENERATED by `fuzzydrive tune`" in f.read_text()
    assert json.loads((tmp_path / "tune_summary.json").read_text())["controllers"]
    run = run_one(RunSpec(sc[0], "flc", 5, "nominal", tmp_path / "x.csv", tuple(vals.items())))
    assert run.ok, run.error
    assert "kp_base" in read_log(tmp_path / "x.csv")[1].header["params"]


def test_run_demo_short(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from fuzzydrive.experiment import demo

    if demo.find_params_dir() is None:
        pytest.skip("no committed params/tuned_*.toml")
    monkeypatch.setattr(demo, "DEMO_SEEDS", 1)
    monkeypatch.setattr(demo, "DEMO_DISTURBANCES", ["nominal"])
    assert demo.run_demo(tmp_path, jobs=2) == 0
    text = (tmp_path / "report.md").read_text()
    assert "tuned gains" in text and "default gains" in text and "paper PID" in text


def test_evaluation_seeds_overlapping_the_tuning_seeds_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Tuned gains scored on the seeds they were tuned on would flatter them."""
    from fuzzydrive.client.params import write_param_file
    from fuzzydrive.experiment.tune import tuning_seeds_of

    d = tmp_path / "params"
    d.mkdir()
    for c, seeds in (("pid", "3..6"), ("hybrid", "1000,1005")):
        write_param_file(
            d / f"tuned_{c}.toml",
            {"kp_base": 3000},
            header=f"GENERATED by `fuzzydrive tune`. Controller {c}; tuning seeds {seeds} (all).",
        )
    assert tuning_seeds_of(d / "tuned_pid.toml") == [3, 4, 5, 6]
    assert tuning_seeds_of(d / "tuned_hybrid.toml") == [1000, 1005]
    argv = ["experiment", "--scenario", "line", "--controllers", "pid,hybrid", "--params", str(d)]
    argv += ["--disturbance", "nominal", "--logs", str(tmp_path / "logs")]
    assert main([*argv, "--seeds", "4"]) == 2
    err = capsys.readouterr().err
    assert "tuned_pid.toml" in err and "3, 4" in err and "tuning seeds" in err
    assert not (tmp_path / "logs").exists()


def test_a_vanished_port_fails_its_run_clearly_and_keeps_the_finished_ones(
    tmp_path: Path,
) -> None:
    """A robot's port that disappears mid-run: no hang, a clear error, the done runs kept."""
    import threading
    import time

    from fuzzydrive.experiment.core import Plan, run_experiment
    from fuzzydrive.experiment.scenarios import make_scenarios
    from fuzzydrive.session.logfile import read_log
    from tests.sim.helpers import pty_server

    # The robot is reached through the server's --link, as a user would: the server removes it
    # before it closes the pty, so once the port is lost the later runs find nothing to open.
    # (Opening the bare /dev/pts/N of a dead server is a race: any process on the machine may
    # get that pty number next, and the run then talks to, or steals bytes from, its pty.)
    link = tmp_path / "robot"
    with pty_server("--speed", "8", "--seed", "1", "--link", str(link)) as (proc, _):
        (sc,) = make_scenarios("line", 0.5)  # 4 s of path: 0.5 s of wall time at speed 8
        plan = Plan([sc], ["pid", "hybrid"], ["nominal"], [1, 2], tmp_path / "logs", port=str(link))
        calls = []

        def vanish_once_recording(log: Path) -> None:
            wait_until(lambda: rows_in(log) >= 5, "the second run's first log rows")
            proc.terminate()

        def before(spec: RunSpec) -> None:
            calls.append(spec)
            if len(calls) == 2:  # the port vanishes during the second run, once it records
                args = (spec.log_path,)
                threading.Thread(target=vanish_once_recording, args=args, daemon=True).start()

        t0 = time.monotonic()
        agg, results = run_experiment(plan, before_each=before, progress=None)
        wall = time.monotonic() - t0
    assert wall < 30.0
    assert [r.ok for r in results] == [True, False, False, False]
    assert results[0].metrics["odo_avg_error_cm"] is not None
    assert "lost" in (results[1].error or "")
    assert "cannot open" in (results[2].error or "")
    assert agg.failed_runs == 3
    _, meta = read_log(results[0].spec.log_path)  # the finished run's log stays on disk
    assert meta.end is not None
    _, meta1 = read_log(results[1].spec.log_path)
    assert any("port_lost" in g.reason for g in meta1.gaps)


def test_a_robot_that_restarts_mid_run_ends_the_run_at_once(tmp_path: Path) -> None:
    """A watchdog/brown-out reset during a run (robot on a pty): a clear failure, no wait for
    the time limit (the restarted robot is idle and would never report 'done')."""
    import threading
    import time

    from fuzzydrive.experiment.runner import RunSpec, run_one
    from fuzzydrive.experiment.scenarios import make_scenarios
    from fuzzydrive_sim.robot import build_robot
    from fuzzydrive_sim.server import PtyServer

    server = PtyServer(build_robot(seed=1), speed=2.0)
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    try:
        (sc,) = make_scenarios("line", 0.5)  # 4 s of path, 2 s of wall time
        threading.Timer(1.0, lambda: setattr(server, "robot", build_robot(seed=1))).start()
        t0 = time.monotonic()
        res = run_one(RunSpec(sc, "pid", 1, "real", tmp_path / "r.csv", port=server.port))
        wall = time.monotonic() - t0
    finally:
        server.stop()
        th.join(5)
        server.close()
    assert not res.ok
    assert res.outcome == "restarted"
    assert "restarted" in (res.error or "")
    assert wall < 5.0


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--offset", "nan", "argument --offset: must be a finite distance"),
        ("--offset", "100", "argument --offset: must be a finite distance"),
        ("--band", "-1", "argument --band: must be a finite distance > 0"),
        ("--band", "nan", "argument --band: must be a finite distance > 0"),
        ("--jobs", "0", "--jobs/-j: must be an integer >= 1"),
    ],
)
def test_bad_options_are_refused_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str, message: str
) -> None:
    argv = ["experiment", "--scenario", "line", "--seeds", "1", "--logs", str(tmp_path / "l")]
    with pytest.raises(SystemExit) as exc:
        main([*argv, option, value])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "l").exists()


def test_tuning_that_cannot_run_is_an_error_not_a_tuned_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every tuning run failing gave J = 1000 everywhere and 'tuned' files of the defaults."""
    from fuzzydrive.experiment.scenarios import make_scenarios
    from fuzzydrive.experiment.tune import parse_seeds, tune_controller

    with pytest.raises(ValueError, match="seed -3: must be >= 0"):
        parse_seeds("-3")
    assert parse_seeds("1-3,10") == [1, 2, 3, 10]
    assert main(["tune", "--tuning-seeds", "-3", "--budget", "2", "-o", str(tmp_path)]) == 2
    assert "must be >= 0" in capsys.readouterr().err
    assert not list(tmp_path.glob("tuned_*.toml"))
    (sc,) = make_scenarios("line", 0.5)
    with pytest.raises(RuntimeError, match="the defaults' tuning runs failed"):
        tune_controller("pid", [sc], [-1], 3)


def test_a_worker_that_dies_fails_its_run_not_the_sweep(tmp_path: Path) -> None:
    """A run whose worker process died (BrokenProcessPool, a Dask worker lost) is one failed
    run; the finished runs are kept and the sweep goes on."""
    from concurrent.futures import Future, ThreadPoolExecutor

    from fuzzydrive.experiment.runner import RunSpec, run_many
    from fuzzydrive.experiment.scenarios import make_scenarios

    class DiesOnSeed2(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
            if args and args[0].seed == 2:
                f: Future[object] = Future()
                f.set_exception(RuntimeError("worker process died"))
                return f
            return super().submit(fn, *args, **kwargs)

    (sc,) = make_scenarios("line", 0.5)
    specs = [RunSpec(sc, "pid", s, "nominal", tmp_path / f"{s}.csv") for s in (1, 2, 3)]
    res = run_many(specs, jobs=2, executor_factory=DiesOnSeed2)
    assert [r.ok for r in res] == [True, False, True]
    assert "worker process died" in (res[1].error or "")
    assert res[1].spec is specs[1]


def test_a_robot_port_that_is_not_there_is_one_error_before_any_prompt(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without the robot, every planned run used to prompt and then fail on its own."""
    argv = ["experiment", "--scenario", "line", "--seeds", "2", "--disturbance", "nominal"]
    argv += ["--port", str(tmp_path / "no-robot"), "--logs", str(tmp_path / "logs")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no-robot" in err and "Put the robot" not in err, err
    assert err.count("\n") == 1, err  # one line

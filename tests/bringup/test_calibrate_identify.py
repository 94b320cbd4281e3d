"""`fuzzydrive calibrate` and `fuzzydrive identify` against the simulator's ground truth."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from fuzzydrive.cli import main
from fuzzydrive_sim.robotfile import validate


def last_json(capsys: pytest.CaptureFixture[str]) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_straight_finds_the_mean_wheel_scale(capsys: pytest.CaptureFixture[str]) -> None:
    # both wheels 1 % larger than the firmware thinks: the robot goes 1 % farther
    port = ("sim://?seed=2&speed=max&set=wheels.diameter_error_left=0.01"
            "&set=wheels.diameter_error_right=0.01")  # fmt: skip
    assert main(["calibrate", "straight", "--port", port, "--yes", "--json"]) == 0
    r = last_json(capsys)
    assert r["scale"] == pytest.approx(1.01, abs=0.002)
    assert r["new"]["wheel_corr_left"] == pytest.approx(1.01, abs=0.002)


@pytest.mark.slow
def test_umbmark_shrinks_the_return_errors_tenfold(capsys: pytest.CaptureFixture[str]) -> None:
    port = "sim://?seed=1&speed=max&disturbance=odobias"  # left +0.5 %, right -0.5 %, base +2 %
    argv = ["calibrate", "umbmark", "--port", port, "--yes", "--verify", "--runs", "2", "--json"]
    assert main(argv) == 0
    r = last_json(capsys)
    assert r["e_left"] == pytest.approx(1.005, abs=0.001)
    assert r["e_right"] == pytest.approx(0.995, abs=0.001)
    assert r["e_wheelbase"] == pytest.approx(1.02, abs=0.002)
    assert max(r["return_errors_after_m"]) * 10 <= max(r["return_errors_before_m"])


def test_dry_run_sets_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    port = "sim://?seed=2&speed=max&set=wheels.diameter_error_left=0.01"
    assert main(["calibrate", "straight", "--port", port, "--yes", "--dry-run"]) == 0
    assert "--dry-run: nothing set" in capsys.readouterr().err


def test_calibrate_on_a_robot_needs_the_measurement() -> None:
    # a port without ground truth and no one to ask: one clear error (the sim hides its truth)
    port = "sim://?seed=2&speed=max&truth=0"
    assert main(["calibrate", "straight", "--port", port, "--yes"]) == 2


def test_identify_writes_a_robot_file_within_5_percent(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    port = ("sim://?seed=1&speed=max&set=motor.tau_s=0.12&set=motor.no_load_rpm=220"
            "&set=motor.gain_right=0.9")  # fmt: skip
    out = tmp_path / "mine.toml"
    assert main(["identify", "--port", port, "-o", str(out), "--yes"]) == 0
    robot = validate(tomllib.loads(out.read_text()))
    m = robot.motor
    assert m.tau_s == pytest.approx(0.12, rel=0.05)
    k = m.no_load_rpm / (m.rated_voltage_v - m.coulomb_v)  # rpm per volt over friction
    k_true = 220 / (12.0 - 1.0)
    assert k * m.gain_left == pytest.approx(k_true * 1.0, rel=0.05)
    assert k * m.gain_right == pytest.approx(k_true * 0.9, rel=0.05)


@pytest.mark.slow
def test_tune_takes_an_identified_robot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = tmp_path / "mine.toml"
    port = "sim://?seed=1&speed=max&set=motor.tau_s=0.12"
    assert main(["identify", "--port", port, "-o", str(robot), "--yes"]) == 0
    out = tmp_path / "params"
    argv = ["tune", "--robot", str(robot), "--controllers", "pid", "--budget", "2",
            "--scenario", "line", "--tuning-seeds", "1000", "-o", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert (out / "tuned_pid.toml").is_file()
    assert main(["tune", "--robot", str(tmp_path / "none.toml"), "-o", str(out)]) == 2

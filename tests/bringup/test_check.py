"""`fuzzydrive check` names every wiring mistake the simulator can be built with, and only those."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fuzzydrive.cli import main
from tests.tools.simbot import SimBot


def check(port: str, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, dict]:
    rc = main(["check", "--port", port, "--yes", "--json", *extra])
    return rc, json.loads(capsys.readouterr().out.strip().splitlines()[-1])


FAULTS = {
    "motors_swapped": {"motors_swapped": 1},
    "motor_left_reversed": {"motor_left_reversed": 1},
    "motor_right_reversed": {"motor_right_reversed": 1},
    "encoders_swapped": {"encoders_swapped": 1},
    "encoder_left_reversed": {"encoder_left_reversed": 1},
    "encoder_right_reversed": {"encoder_right_reversed": 1},
}


def test_a_correct_robot_gives_no_finding(capsys: pytest.CaptureFixture[str]) -> None:
    rc, rep = check("sim://?seed=1&speed=max", capsys)
    assert rc == 0 and rep["findings"] == []
    assert set(rep["deadband_duty"]) == {"left", "right"}
    assert 20 <= rep["deadband_duty"]["left"] <= 50  # static friction 1.2 V of 10 V: duty 31
    # no-load top speed: 350 RPM at 12 V less the L298N's 2 V drop and the friction
    assert 250 < rep["top_speed_rpm"]["left"] < 320
    assert abs(rep["counts_per_rev"] - 360) < 20


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_each_wiring_mistake_is_named_with_its_fix(
    fault: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, rep = check(f"sim://?seed=1&speed=max&set=wiring.{fault}=true", capsys)
    assert rc == 1
    assert [f["fix"] for f in rep["findings"]] == [FAULTS[fault]]


@pytest.mark.parametrize("wheel", ["left", "right"])
def test_a_dead_encoder_is_named_and_not_fixed_by_a_parameter(
    wheel: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, rep = check(f"sim://?seed=1&speed=max&set=wiring.encoder_{wheel}_dead=true", capsys)
    assert rc == 1
    (finding,) = rep["findings"]
    assert (
        finding["fix"] == {} and f"the {wheel} wheel's encoder gives no counts" in finding["what"]
    )


def test_two_mistakes_at_once(capsys: pytest.CaptureFixture[str]) -> None:
    port = "sim://?seed=1&speed=max&set=wiring.motors_swapped=true&set=wiring.encoder_left_reversed=true"
    rc, rep = check(port, capsys)
    assert rc == 1
    fixes = {k: v for f in rep["findings"] for k, v in f["fix"].items()}
    assert fixes == {"motors_swapped": 1, "encoder_left_reversed": 1}


def test_apply_fixes_a_robot_for_good(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The fixes are saved in the robot's EEPROM: the next check finds the robot right."""
    with SimBot(
        link=tmp_path / "robot", speed=8.0,
        overrides=("wiring.motor_right_reversed=true", "wiring.encoders_swapped=true"),
    ) as bot:  # fmt: skip
        rc, rep = check(str(bot.link), capsys, "--apply")
        assert rc == 1 and len(rep["findings"]) == 2
        rc, rep = check(str(bot.link), capsys)
        assert rc == 0 and rep["findings"] == [], rep
        names = ["motor_right_reversed", "encoders_swapped", "ff_deadband", "diag_divider"]
        assert main(["param", "get", *names, "stall_duty", "--port", str(bot.link), "--json"]) == 0
        got = {r["name"]: r["value"] for r in json.loads(capsys.readouterr().out.splitlines()[-1])}
        assert got["motor_right_reversed"] == 1 and got["encoders_swapped"] == 1
        assert 20 <= got["ff_deadband"] <= 50
        assert got["diag_divider"] == 25 and got["stall_duty"] == 100  # put back after the check

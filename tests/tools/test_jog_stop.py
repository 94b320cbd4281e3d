"""`fuzzydrive jog` (keys in, TWIST out) and the one-shot `disarm` / `estop` commands."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive.tools.jog import Jog, split_keys
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot
from tests.waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]
STATE = DEFAULT.enums["SafetyState"]


def test_keys_and_arrows_map_to_actions() -> None:
    assert split_keys(b"ww\x1b[A s\x1b[Dq") == [
        "faster",
        "faster",
        "faster",
        "stop",
        "slower",
        "left",
        "quit",
    ]
    assert split_keys(b"\x1b") == ["quit"]  # a lone Esc
    assert split_keys(b"xyz") == []


def test_the_twist_stays_within_the_robots_limits() -> None:
    j = Jog(v_max=0.3, w_max=1.0, v_step=0.2, w_step=0.6)
    for a in ("faster", "faster", "left", "left"):
        j.key(a)
    assert (j.v, j.w) == (0.3, 1.0)
    j.key("stop")
    assert (j.v, j.w) == (0.0, 0.0)
    j.key("smaller")
    j.key("slower")
    assert j.v == -0.1


def test_jog_drives_stops_and_disarms(tmp_path: Path) -> None:
    with SimBot(link=tmp_path / "robot", speed=1.0) as bot:
        proc = subprocess.Popen(
            [sys.executable, "-m", "fuzzydrive", "jog", "--port", str(bot.link)],
            stdin=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
        )
        assert proc.stdin is not None
        try:
            wait_until(lambda: bot.core_state()["state"] == STATE["ARMED"], "the robot armed")
            proc.stdin.write(b"ww")
            proc.stdin.flush()
            wait_until(
                lambda: bot.core_state()["tw_v_target_mm_s_q10"] == 100 * 1024,
                "two speed steps (0.1 m/s) to reach the robot",
            )
            proc.stdin.write(b" ")
            proc.stdin.flush()
            wait_until(lambda: bot.core_state()["tw_v_target_mm_s_q10"] == 0, "space to stop")
            proc.stdin.write(b"q")
            proc.stdin.flush()
            assert proc.wait(timeout=30) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
        assert bot.core_state()["state"] == STATE["DISARMED"]
        assert proc.stderr is not None
        err = proc.stderr.read().decode()
        assert "quit; disarmed" in err and "cmd v +0.10 m/s" in err


def test_jog_disarms_when_its_input_ends(tmp_path: Path) -> None:
    with SimBot(link=tmp_path / "robot", speed=1.0) as bot:
        proc = subprocess.run(
            [sys.executable, "-m", "fuzzydrive", "jog", "--port", str(bot.link)],
            input=b"w",
            capture_output=True,
            cwd=ROOT,
            timeout=60,
            check=False,
            env=dict(os.environ),
        )
        assert proc.returncode == 0, proc.stderr
        assert b"end of input; disarmed" in proc.stderr
        assert bot.core_state()["state"] == STATE["DISARMED"]


def test_estop_latches_until_cleared_and_disarm_says_what_it_found(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with SimBot(link=tmp_path / "robot", speed=5.0) as bot:
        port = ["--port", str(bot.link)]
        assert run_cli(["estop", *port]) == 0
        assert bot.core_state()["state"] == STATE["ESTOP"]
        assert run_cli(["disarm", *port]) == 0
        assert "motors already off; state estop" in capsys.readouterr().err
        assert run_cli(["estop", "--clear", *port]) == 0
        assert bot.core_state()["state"] == STATE["DISARMED"]
        assert run_cli(["estop", "--clear", *port]) == 0
        assert "nothing to do; state disarmed" in capsys.readouterr().err
        assert run_cli(["disarm", *port]) == 0
        assert "disarmed; state disarmed" in capsys.readouterr().err

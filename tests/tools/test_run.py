"""`fuzzydrive run`: arm, trajectory, log, disarm — also on errors and Ctrl-C."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fuzzydrive.protocol import Message
from fuzzydrive.session import recorder
from fuzzydrive.session.logfile import read_log
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot
from tests.waiting import rows_in, wait_until


def _bot(tmp_path: Path, sent: list[Message]) -> SimBot:
    return SimBot(link=tmp_path / "robot", speed=8.0, on_frame=sent.append)


def _line_run(bot: SimBot, out: Path, **popen: Any) -> subprocess.Popen[str]:
    """`fuzzydrive run` of a 3 m line on ``bot`` in its own process (stderr piped)."""
    root = Path(__file__).resolve().parents[2]
    argv = ["run", "--port", str(bot.link), "-t", "line", "--length", "3", "-o", str(out), "-q"]
    return subprocess.Popen(
        [sys.executable, "-m", "fuzzydrive", *argv],
        cwd=root,
        env=dict(os.environ, PYTHONPATH=str(root)),
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


@pytest.mark.slow
def test_run_circle(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sent: list[Message] = []
    params = tmp_path / "p.toml"
    params.write_text("kp_base = 2.2\nki_base = 0.4\n")
    out = tmp_path / "circle.csv"
    with _bot(tmp_path, sent) as bot:
        rc = run_cli(
            [
                "run",
                "--port",
                str(bot.link),
                "-t",
                "circle",
                "--radius",
                "0.3",
                "--speed",
                "0.3",
                "--offset-y",
                "-0.1",
                "-c",
                "pid",
                "--params",
                str(params),
                "-o",
                str(out),
                "--tail",
                "0.3",
                "--json",
                "-q",
            ]
        )
        assert bot.core_state()["state"] == 0
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["outcome"] == "done"
    order = [
        m.name
        for m in sent
        if m.name
        in ("SET_MODE", "PARAM_SET", "ARM", "START_TRAJECTORY", "STOP_TRAJECTORY", "DISARM")
    ]
    assert order[0] == "SET_MODE" and order[-1] == "DISARM"
    assert order.index("ARM") < order.index("START_TRAJECTORY") < order.index("DISARM")
    assert sum(1 for n in order if n == "PARAM_SET") == 2
    cols, meta = read_log(out)
    assert "controller=pid" in meta.header["run"]
    # the start offsets change the run, so the log records them
    assert "offset_y_m=-0.1 " in meta.header["run"], meta.header["run"]
    running = cols["traj_state"] == 1
    assert running.sum() > 100  # 2 pi 0.3 / 0.3 = 6.3 s at 50 Hz
    assert np.all(cols["controller"][running] == 0)
    assert np.all(cols["kp_milli"][running] > 0)


@pytest.mark.parametrize("exc", [RuntimeError("log broke"), KeyboardInterrupt()])
def test_run_disarms_on_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exc: BaseException
) -> None:
    sent: list[Message] = []
    calls = {"n": 0}
    real = recorder.Recorder.handle

    def failing(self: recorder.Recorder, r: Any) -> None:
        calls["n"] += 1
        if calls["n"] > 60:
            raise exc
        real(self, r)

    monkeypatch.setattr(recorder.Recorder, "handle", failing)
    with _bot(tmp_path, sent) as bot:
        args = [
            "run",
            "--port",
            str(bot.link),
            "-t",
            "line",
            "--length",
            "3",
            "-o",
            str(tmp_path / "x.csv"),
            "-q",
        ]
        if isinstance(exc, KeyboardInterrupt):
            assert run_cli(args) == 1
        else:
            with pytest.raises(RuntimeError, match="log broke"):
                run_cli(args)
        names = [m.name for m in sent]
        assert "START_TRAJECTORY" in names
        assert names.index("DISARM") > names.index("START_TRAJECTORY")
        assert bot.core_state()["state"] == 0


def test_run_refuses_bad_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        run_cli(
            [
                "run",
                "--port",
                "loop://",
                "-t",
                "circle",
                "--speed",
                "5",
                "-o",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    assert "--speed allows -2..2 m/s" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("kp_base = 100\n")
    assert (
        run_cli(
            [
                "run",
                "--port",
                "loop://",
                "-t",
                "line",
                "--params",
                str(bad),
                "-o",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    assert "out of range" in capsys.readouterr().err


@pytest.mark.slow
def test_sigterm_disarms_and_finishes_the_log(tmp_path: Path) -> None:
    """`timeout`, a harness or systemd stop a run with SIGTERM: the robot must still disarm."""
    import signal

    sent: list[Message] = []
    out = tmp_path / "term.csv"
    with _bot(tmp_path, sent) as bot:
        proc = _line_run(bot, out)
        wait_until(lambda: "START_TRAJECTORY" in [m.name for m in sent], "START_TRAJECTORY")
        wait_until(lambda: rows_in(out) > 20, "rows of the running trajectory")
        assert bot.core_state()["state"] == 1  # armed and driving
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=15)
        assert bot.core_state()["state"] == 0, err  # disarmed before the tool exited
    assert proc.returncode not in (0, -signal.SIGTERM), err
    assert "Traceback" not in err and "disarmed" in err
    cols, meta = read_log(out)
    assert meta.end is not None and meta.end["rows"] == len(cols["t_ms"]) > 10


@pytest.mark.slow
def test_run_gives_up_on_a_port_that_does_not_return(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The cable is pulled mid-run and stays out: a clear error in bounded time, not a hang."""
    import threading

    sent: list[Message] = []
    out = tmp_path / "lost.csv"
    bot = _bot(tmp_path, sent).start()
    rc: list[int] = []
    argv = ["run", "--port", str(bot.link), "-t", "line", "--length", "3", "-o", str(out), "-q"]
    th = threading.Thread(target=lambda: rc.append(run_cli(argv)), daemon=True)
    th.start()
    wait_until(lambda: "START_TRAJECTORY" in [m.name for m in sent], "START_TRAJECTORY")
    wait_until(lambda: rows_in(out) > 20, "rows of the running trajectory")
    bot.stop()  # the port vanishes for good
    th.join(40)
    assert not th.is_alive(), "fuzzydrive run still waiting for the port"
    assert rc == [2]
    err = capsys.readouterr().err
    assert "did not come back" in err and "power the motors off" in err
    assert "Traceback" not in err
    cols, meta = read_log(out)
    assert len(meta.gaps) == 1 and meta.gaps[0].end_s is None
    assert meta.end is not None and len(cols["t_ms"]) > 10


def test_run_ends_when_the_robot_restarts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A brown-out mid-run reboots the robot disarmed with the port open: the run is over."""
    import threading

    sent: list[Message] = []
    out = tmp_path / "reboot.csv"
    with _bot(tmp_path, sent) as bot:
        rc: list[int] = []
        argv = ["run", "--port", str(bot.link), "-t", "line", "--length", "3", "-o", str(out)]
        th = threading.Thread(target=lambda: rc.append(run_cli([*argv, "-q", "--json"])))
        th.daemon = True
        th.start()
        wait_until(lambda: "START_TRAJECTORY" in [m.name for m in sent], "START_TRAJECTORY")
        wait_until(lambda: rows_in(out) > 20, "rows of the running trajectory")
        bot.reboot(reset_cause=4)  # brown-out
        th.join(20)
        assert not th.is_alive(), "fuzzydrive run still waiting for a trajectory that is gone"
    assert rc == [1]
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["outcome"] == "interrupted (robot restarted)" and summary["restarts"] == 1
    _, meta = read_log(out)
    assert len(meta.gaps) == 1 and "reset brown_out" in meta.gaps[0].reason


def test_log_file_that_fills_up_disarms_and_keeps_the_rows(tmp_path: Path) -> None:
    """A log that can no longer be written (disk full; here the file size limit, EFBIG, which
    Python receives as an error instead of SIGXFSZ) ends the run with a one-line error: the robot
    is disarmed and every row flushed before stays readable."""
    import resource

    sent: list[Message] = []
    out = tmp_path / "full.csv"
    limit = 16 * 1024

    def small_files() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    with _bot(tmp_path, sent) as bot:
        proc = _line_run(bot, out, preexec_fn=small_files)
        _, err = proc.communicate(timeout=60)
        assert "START_TRAJECTORY" in [m.name for m in sent], err
        assert bot.core_state()["state"] == 0, err  # disarmed before the tool exited
    assert proc.returncode == 2, err
    assert f"cannot write {out}: File too large" in err and "Traceback" not in err, err
    assert "disarmed" in err
    assert out.stat().st_size == limit
    cols, meta = read_log(out)  # the cut-off last row is dropped
    assert meta.end is None and len(cols["t_ms"]) > 10
    assert np.all(np.diff(cols["t_ms"].astype(int)) == 20)


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["-t", "line", "--speed", "1.5"], "above the robot's v_max 0.6 m/s"),
        (["-t", "circle", "--radius", "0.1", "--speed", "0.5"], "turn rate of 5 rad/s"),
    ],
)
def test_a_path_beyond_the_robots_limits_is_refused_before_arming(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], why: str
) -> None:
    sent: list[Message] = []
    with _bot(tmp_path, sent) as bot:
        rc = run_cli(["run", "--port", str(bot.link), *argv, "-o", str(tmp_path / "x.csv"), "-q"])
    assert rc == 2
    assert why in capsys.readouterr().err
    assert not any(m.name in ("ARM", "START_TRAJECTORY") for m in sent)


def test_a_raised_limit_lets_the_same_path_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params = tmp_path / "fast.toml"
    params.write_text("v_max = 1.6\n")  # m/s
    with _bot(tmp_path, []) as bot:
        rc = run_cli(
            [
                "run",
                "--port",
                str(bot.link),
                "-t",
                "line",
                "--length",
                "0.5",
                "--speed",
                "1.5",
                "--params",
                str(params),
                "-o",
                str(tmp_path / "x.csv"),
                "-q",
                "--json",
            ]
        )
    assert rc == 0
    out = capsys.readouterr()
    summary = json.loads(out.out.strip().splitlines()[-1])
    assert summary["tracking"]["odo_avg_error_cm"] >= 0
    line = next(x for x in out.err.splitlines() if "tracking:" in x)
    assert "average error" in line and "lost frames 0" in line


def test_a_stalled_wheel_ends_the_run_with_the_fault_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Static friction above the supply voltage: the wheels never turn whatever the duty, as
    # with the encoders unplugged. The robot's stall fault stops the motors; the run names it
    # and fails instead of ending "done".
    out = tmp_path / "stall.csv"
    with SimBot(link=tmp_path / "robot", speed=8.0, overrides=("motor.static_v=30",)) as bot:
        args = ["run", "--port", str(bot.link), "-t", "line", "--length", "1", "--speed", "0.3"]
        rc = run_cli([*args, "-o", str(out), "--tail", "0.1", "--json", "-q"])
        assert bot.core_state()["state"] == 3  # fault, motors off
    assert rc == 1
    captured = capsys.readouterr()
    summary = json.loads(captured.out.strip().splitlines()[-1])
    assert summary["outcome"] == "fault (stall)"
    assert "run ended: fault (stall)" in captured.err

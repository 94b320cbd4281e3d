"""`fuzzydrive log`: the CSV against the robot's own record, reconnects, a killed logger."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.cli import main as cli_main
from fuzzydrive.session.logfile import read_log, robot_time_s, telemetry_columns
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot
from tests.waiting import rows_in, wait_until

ROOT = Path(__file__).resolve().parents[2]


def sent_by_t(bot: SimBot, name: str) -> dict[int, dict[str, int]]:
    return {
        int(m["t_ms"]): {k: int(v) for k, v in m.fields.items()} for m in bot.sent if m.name == name
    }


def test_log_matches_the_robots_record(
    bot: SimBot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.csv"
    assert (
        run_cli(["log", "--port", str(bot.link), "-o", str(out), "--duration", "4", "--json", "-q"])
        == 0
    )
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    cols, meta = read_log(out)
    assert meta.columns == [c.name for c in telemetry_columns()]
    assert meta.units["x_mm"] == "mm" and meta.units["host_time_s"] == "s"
    assert meta.units["gt_x_um"] == "um" and meta.header["ground_truth"] == "yes"
    assert meta.end is not None and meta.end["rows"] == len(cols["t_ms"]) == summary["rows"]
    assert summary["lost_frames"] == 0 and summary["crc_errors"] == 0
    t = cols["t_ms"].astype(int)
    assert len(t) >= 190 and np.all(np.diff(t) == 20)  # 4 s at 50 Hz, none missing
    assert np.all(np.diff(cols["host_time_s"]) >= 0)
    tel, gt = sent_by_t(bot, "TELEMETRY"), sent_by_t(bot, "SIM_GROUND_TRUTH")
    for i in range(len(t)):
        want = tel[int(t[i])]
        assert {k: int(cols[k][i]) for k in want} == want
        g = gt[int(t[i])]
        assert int(cols["gt_x_um"][i]) == g["x_um"] and int(cols["gt_t_ms"][i]) == g["t_ms"]
    # other readers: numpy with names, and the comment lines skipped
    arr = np.genfromtxt(out, delimiter=",", names=True, comments="#")
    assert arr.shape == t.shape and np.array_equal(arr["t_ms"], cols["t_ms"])


@pytest.mark.slow
def test_port_vanishes_mid_log_and_returns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    link = tmp_path / "robot"
    out = tmp_path / "gap.csv"
    bot1 = SimBot(link=link, speed=5.0).start()
    rc: list[int] = []
    th = threading.Thread(
        target=lambda: rc.append(
            run_cli(
                ["log", "--port", str(link), "-o", str(out), "--duration", "16", "--json", "-q"]
            )
        )
    )
    th.start()
    wait_until(lambda: rows_in(out) > 30, "the first rows of the log")
    bot1.stop()  # the port vanishes (pty closed, link removed)
    snapshot = out.read_text()
    bot2 = SimBot(link=link, speed=5.0).start()  # back on the same path, rebooted
    th.join(30)
    bot2.stop()
    assert rc == [0]
    text = out.read_text()
    assert text.startswith(snapshot)  # nothing written before the outage is lost
    cols, meta = read_log(out)
    assert len(meta.gaps) == 1 and meta.gaps[0].end_s is not None
    assert meta.gaps[0].end_s >= meta.gaps[0].start_s  # closed (ms resolution: may be equal)
    assert meta.end is not None and meta.end["reconnects"] == 1 and meta.end["port_lost"] == 1
    seg = cols["segment"].astype(int)
    assert set(seg) == {0, 1}
    for s, bot in ((0, bot1), (1, bot2)):
        t = cols["t_ms"][seg == s].astype(int)
        assert len(t) > 20 and np.all(np.diff(t) == 20)
        tel = sent_by_t(bot, "TELEMETRY")
        assert all(int(cols["x_mm"][seg == s][i]) == tel[int(t[i])]["x_mm"] for i in range(len(t)))
    # the time axis continues across the gap
    rt = robot_time_s(cols)
    assert np.all(np.diff(rt) > 0)
    assert "reconnects 1" in capsys.readouterr().err


def test_an_outage_longer_than_the_stall_timeout_is_survived(tmp_path: Path) -> None:
    """The no-telemetry clock restarts at the reconnect: a long outage is not a stall."""
    link = tmp_path / "robot"
    out = tmp_path / "outage.csv"
    bot1 = SimBot(link=link, speed=5.0).start()
    rc: list[int] = []
    argv = ["log", "--port", str(link), "-o", str(out), "--stall-timeout", "0.5", "-q"]
    th = threading.Thread(target=lambda: rc.append(run_cli([*argv, "--duration", "12"])))
    th.start()
    wait_until(lambda: rows_in(out) >= 30, "rows in the log before the outage")
    bot1.stop()
    time.sleep(1.5)  # not a wait for anything: the outage under test, three stall timeouts long
    bot2 = SimBot(link=link, speed=5.0).start()
    th.join(30)
    bot2.stop()
    assert rc == [0]
    cols, meta = read_log(out)
    assert len(meta.gaps) == 1 and meta.gaps[0].end_s is not None
    assert meta.gaps[0].end_s - meta.gaps[0].start_s >= 1.4
    assert (cols["segment"] == 1).sum() > 100, "the log must go on after the reconnect"


def test_killed_logger_leaves_a_valid_file(bot: SimBot, tmp_path: Path) -> None:
    out = tmp_path / "killed.csv"
    code = (
        "import sys; sys.argv=['x']; from tests.tools.helpers import run_cli; "
        f"run_cli(['log', '--port', {str(bot.link)!r}, '-o', {str(out)!r}, '-q'])"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env)
    wait_until(lambda: rows_in(out) >= 40, "rows of the log")
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    cols, meta = read_log(out)
    assert meta.end is None  # it did not finish
    assert len(cols["t_ms"]) >= 40 and np.all(np.diff(cols["t_ms"]) == 20)
    arr = np.genfromtxt(out, delimiter=",", names=True, comments="#", invalid_raise=False)
    assert len(arr) >= 40


def test_log_without_robot_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        run_cli(
            [
                "log",
                "--port",
                str(tmp_path / "nothing"),
                "-o",
                str(tmp_path / "x.csv"),
                "--hello-timeout",
                "0.3",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "cannot open" in err and "Traceback" not in err


@pytest.mark.slow
def test_port_that_never_returns_is_recorded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    link = tmp_path / "robot"
    out = tmp_path / "lost.csv"
    bot = SimBot(link=link, speed=5.0).start()
    rc: list[int] = []
    th = threading.Thread(
        target=lambda: rc.append(
            run_cli(["log", "--port", str(link), "-o", str(out), "--duration", "5", "-q"])
        )
    )
    th.start()
    wait_until(lambda: rows_in(out) > 20, "the first rows of the log")
    bot.stop()
    th.join(30)
    assert rc == [2]
    assert "did not come back" in capsys.readouterr().err
    cols, meta = read_log(out)
    assert len(meta.gaps) == 1 and meta.gaps[0].end_s is None
    assert meta.end is not None and meta.end["port_lost"] == 1 and meta.end["reconnects"] == 0
    assert len(cols["t_ms"]) > 20


@pytest.mark.slow
def test_sigterm_ends_the_log_cleanly(bot: SimBot, tmp_path: Path) -> None:
    """SIGTERM (`timeout 60 fuzzydrive log ...`) ends the log as Ctrl-C does: the end line."""
    out = tmp_path / "term.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzydrive", "log", "--port", str(bot.link), "-o", str(out), "-q"],
        cwd=ROOT,
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_until(lambda: rows_in(out) >= 30, "rows of the log")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0 and "Traceback" not in err, err
    cols, meta = read_log(out)
    assert meta.end is not None and meta.end["rows"] == len(cols["t_ms"]) >= 30


@pytest.mark.slow
def test_robot_reboot_without_losing_the_port_starts_a_segment(
    bot: SimBot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A watchdog or brown-out reset with the USB link up: t_ms restarts from 0."""
    out = tmp_path / "reboot.csv"
    rc: list[int] = []
    argv = ["log", "--port", str(bot.link), "-o", str(out), "--duration", "8", "-q", "--json"]
    th = threading.Thread(target=lambda: rc.append(run_cli(argv)), daemon=True)
    th.start()
    wait_until(lambda: rows_in(out) > 20, "the first rows of the log")
    bot.reboot()
    th.join(30)
    assert rc == [0]
    cols, meta = read_log(out)
    seg = cols["segment"].astype(int)
    assert set(seg) == {0, 1}
    assert len(meta.gaps) == 1 and "restarted" in meta.gaps[0].reason
    assert cols["t_ms"][seg == 1][0] < cols["t_ms"][seg == 0][-1]
    rt = robot_time_s(cols)
    assert np.all(np.diff(rt) >= 0)  # one time axis across the reboot (no outage: may touch)
    assert np.all(np.diff(rt[seg == 0]) > 0) and np.all(np.diff(rt[seg == 1]) > 0)
    # --duration is robot time summed over segments: the reboot does not stretch it
    assert 7.5 <= float(rt[-1] - rt[0]) <= 8.5
    assert meta.end is not None and meta.end["segments"] == 2


@pytest.mark.parametrize("nth", [1, 40])
def test_interrupt_right_after_a_row_is_written_keeps_the_count(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, nth: int
) -> None:
    """Ctrl-C (or SIGTERM) lands between bytecodes: right after a row reached the file, before
    the recorder counted it and released the held row, the end line said one row less and the
    finish wrote the held row a second time. The signal is sent from inside the write, the
    worst place; it must take effect once the row's bookkeeping is done."""
    from fuzzydrive.session import logfile

    real_row = logfile.LogWriter.row
    rows_seen = {"n": 0}

    def row_then_interrupt(self: logfile.LogWriter, values: dict[str, float | int | None]) -> None:
        real_row(self, values)
        rows_seen["n"] += 1
        if rows_seen["n"] == nth:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(logfile.LogWriter, "row", row_then_interrupt)
    out = tmp_path / "int.csv"
    argv = ["log", "--port", "sim://?speed=max&seed=2", "-o", str(out), "--duration", "5", "-q"]
    cli_main(argv)  # the real entry point: its signal handlers make the deferral work
    cols, meta = read_log(out)
    t = cols["t_ms"].astype(int)
    assert meta.end is not None and meta.end["rows"] == len(t) >= nth
    assert len(set(t.tolist())) == len(t), "a row written twice"

"""`fuzzydrive plot`, `monitor` and `flash`."""

from __future__ import annotations

import io
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.session.logfile import read_log
from fuzzydrive.session.logplot import plot_log
from tests.tools.helpers import run_cli
from tests.tools.simbot import SimBot


@pytest.fixture(scope="module")
def circle_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("plot")
    out = d / "circle.csv"
    # odobias: 1 % wheel-diameter difference, so the truth and the odometry panels differ
    with SimBot(link=d / "robot", speed=10.0, disturbance="odobias") as bot:
        assert (
            run_cli(
                [
                    "run",
                    "--port",
                    str(bot.link),
                    "-t",
                    "circle",
                    "--radius",
                    "0.25",
                    "--speed",
                    "0.3",
                    "-o",
                    str(out),
                    "--tail",
                    "0.2",
                    "-q",
                ]
            )
            == 0
        )
    return out


@pytest.mark.slow
def test_plot_panels_have_data(circle_log: Path, tmp_path: Path) -> None:
    cols, meta = read_log(circle_log)
    fig = plot_log(cols, meta, "test")
    assert len(fig.axes) == 5  # the four panels, then (c)'s right axis for Ki [rad/s^2]
    panels, ki_axis = fig.axes[:4], fig.axes[4]
    assert [ln.get_label() for ln in ki_axis.get_lines()] == ["Ki [rad/s²] (right axis)"]
    assert ki_axis.get_ylabel() == "Ki [rad/s²]" and panels[2].get_ylabel() == "Kp, Kd [rad/s]"
    labels = []
    for ax in panels:
        lines = ax.get_lines() + (ki_axis.get_lines() if ax is panels[2] else [])
        data = [ln for ln in lines if len(np.asarray(ln.get_xdata())) > 50]
        assert len(data) >= 2, ax.get_title()
        for ln in data:
            y = np.asarray(ln.get_ydata(), dtype=float)
            assert np.isfinite(y).any()
        labels += [ln.get_label() for ln in lines]
    assert "ground truth (simulator)" in labels and "position error (ground truth)" in labels
    a = fig.axes[0]
    x = np.asarray(a.get_lines()[1].get_xdata())
    assert np.ptp(x) > 0.4  # the 0.25 m circle is there
    png = tmp_path / "fig.png"
    assert run_cli(["plot", str(circle_log), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 30_000


def test_plot_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("# nothing\n")
    assert run_cli(["plot", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    assert "not a fuzzydrive log" in capsys.readouterr().err


@pytest.mark.slow
def test_monitor_once_and_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # in real time: the robot times the lines show are then host seconds
    with SimBot(link=tmp_path / "robot", speed=1.0) as bot:
        assert run_cli(["monitor", "--port", str(bot.link), "--once", "--json"]) == 0
        out = capsys.readouterr().out.strip().splitlines()
        assert out[0].startswith("t=") and "state=disarmed" in out[0]
        assert json.loads(out[-1])["telemetry"]["state"] == 0
        # the lines come at the rate asked for once telemetry flows (the first needs a
        # TELEMETRY_DIAG, sent at 2 Hz, so how long after the start depends on the phase): the
        # spacing of their robot times, not their count, is the rate; an explicit --rate is
        # taken as given off a terminal too (the default there is 1 Hz)
        for rate in (4, 5):
            argv = ["monitor", "--port", str(bot.link), "--duration", "1.8", "--rate", str(rate)]
            assert run_cli(argv) == 0
            lines = capsys.readouterr().out.strip().splitlines()
            assert 3 <= len(lines) <= 1.8 * rate + 1, lines
            t = [float(ln.split()[0].removeprefix("t=").removesuffix("s")) for ln in lines]
            gaps = sorted(b - a for a, b in itertools.pairwise(t))
            assert 0.6 / rate <= gaps[len(gaps) // 2] <= 1.6 / rate, (rate, t)


def test_monitor_tty_view(tmp_path: Path) -> None:
    import argparse

    from fuzzydrive.tools import monitor

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    out = Tty()
    with SimBot(link=tmp_path / "robot") as bot:
        args = argparse.Namespace(
            port=str(bot.link), hello_timeout=5.0, rate=5.0, once=True, duration=None, json=False
        )
        assert monitor.main(args, out) == 0
    text = out.getvalue()
    assert text.startswith("\x1b[H\x1b[J")
    for word in ("pose", "reference", "error", "gains", "tick", "host", "truth"):
        assert word in text


def test_flash_messages(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert run_cli(["flash", "--port", "/dev/ttyACM0", "--hex", str(tmp_path / "no.hex")]) == 2
    assert "make firmware" in capsys.readouterr().err
    hexf = tmp_path / "fw.hex"
    hexf.write_text(":00000001FF\n")
    monkeypatch.setenv("PATH", str(tmp_path))
    assert run_cli(["flash", "--port", "/dev/ttyACM0", "--hex", str(hexf)]) == 2
    assert "apt-get install avrdude" in capsys.readouterr().err
    assert run_cli(["flash", "--port", "/dev/ttyACM0", "--hex", str(hexf), "--dry-run"]) == 0
    err = capsys.readouterr().err
    assert f"-p atmega328p -c arduino -P /dev/ttyACM0 -b 115200 -D -U flash:w:{hexf}:i" in err
    fake = tmp_path / "avrdude"
    fake.write_text('#!/bin/sh\necho "$@" > ' + str(tmp_path / "args") + "\n")
    fake.chmod(0o755)
    assert run_cli(["flash", "--port", "/dev/ttyACM0", "--hex", str(hexf)]) == 0
    assert "flash:w:" in (tmp_path / "args").read_text()


def test_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    for cmd in ("info", "log", "monitor", "param", "run", "plot", "flash"):
        with pytest.raises(SystemExit):
            run_cli([cmd, "--help"])
        assert "examples:" in capsys.readouterr().out


@pytest.mark.slow
def test_monitor_without_telemetry_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """telemetry_divider = 0: `monitor --once` ends with the reason instead of waiting forever."""
    import threading

    with SimBot(link=tmp_path / "robot", speed=5.0) as bot:
        port = ["--port", str(bot.link)]
        assert run_cli(["param", "set", "telemetry_divider", "0", *port]) == 0
        rc: list[int] = []
        th = threading.Thread(target=lambda: rc.append(run_cli(["monitor", *port, "--once"])))
        th.daemon = True
        th.start()
        th.join(20)
        assert not th.is_alive(), "monitor --once still waiting for telemetry"
    assert rc == [2]
    assert "no telemetry" in capsys.readouterr().err

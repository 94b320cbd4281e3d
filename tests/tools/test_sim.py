"""The host tools against the simulator: through ``sim://`` and through its pty."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive.session.logfile import read_log
from fuzzydrive.session.logplot import plot_log
from tests.tools.helpers import needs_sim, run_cli
from tests.waiting import rows_in, wait_until

pytestmark = needs_sim
URL = "sim://?seed=3&speed=max"


@pytest.fixture
def sim_record(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[bytes]]:
    """Every byte the simulated robots send, as the simulator produced them (its own record)."""
    from fuzzydrive_sim import robot as sim_robot

    record: list[bytes] = []
    real = sim_robot.SimRobot.tick

    def tick(self: sim_robot.SimRobot) -> bytes:
        out = real(self)
        record.append(out)
        return out

    monkeypatch.setattr(sim_robot.SimRobot, "tick", tick)
    yield record


def test_sim_url_run_matches_the_simulators_record(
    sim_record: list[bytes], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "circle.csv"
    assert (
        run_cli(
            [
                "run",
                "--port",
                URL,
                "-t",
                "circle",
                "--radius",
                "0.5",
                "--speed",
                "0.2",
                "-c",
                "hybrid",
                "-o",
                str(out),
                "-q",
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["outcome"] == "done" and summary["lost_frames"] == 0
    sent = DEFAULT.decode_frames(b"".join(sim_record))
    tel = {int(m["t_ms"]): m.fields for m in sent if m.name == "TELEMETRY"}
    gt = {int(m["t_ms"]): m.fields for m in sent if m.name == "SIM_GROUND_TRUTH"}
    cols, meta = read_log(out)
    t = cols["t_ms"].astype(int)
    assert meta.has_ground_truth and len(t) > 15 * 50  # 1 m circle at 0.2 m/s: 15.7 s
    # every frame the simulator sent in the logged span is in the log, exactly
    assert [k for k in sorted(tel) if t[0] <= k <= t[-1]] == list(t)
    for i in range(0, len(t), 7):
        assert {k: int(cols[k][i]) for k in tel[t[i]]} == {k: int(v) for k, v in tel[t[i]].items()}
        assert int(cols["gt_x_um"][i]) == gt[t[i]]["x_um"]
        assert int(cols["gt_theta_urad"][i]) == gt[t[i]]["theta_urad"]
    # the pen on the floor and the odometry agree to a few cm after one lap (nominal robot)
    err = np.hypot(cols["gt_x_um"] / 1000 - cols["x_mm"], cols["gt_y_um"] / 1000 - cols["y_mm"])
    assert np.nanmax(err) < 100
    fig = plot_log(cols, meta)
    assert all(len(ax.get_lines()) >= 2 for ax in fig.axes[:4])  # the panels (5th: Ki's axis)


def test_sim_url_info_param_monitor(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(["info", "--port", URL, "--json"]) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert d["schema_match"] and "simulator" in d["flags"] and d["gain_table_match"] is True
    assert run_cli(["param", "set", "kp_base", "30.5", "--port", URL]) == 2
    assert "out of range" in capsys.readouterr().err
    dump = tmp_path / "sim.toml"
    assert run_cli(["param", "dump", "--port", URL, "-o", str(dump)]) == 0
    assert run_cli(["param", "apply", str(dump), "--port", URL]) == 0
    assert run_cli(["monitor", "--port", URL, "--once"]) == 0
    assert "state=disarmed" in capsys.readouterr().out
    assert run_cli(["log", "--port", URL, "-o", str(tmp_path / "l.csv"), "--duration", "5"]) == 0
    cols, _ = read_log(tmp_path / "l.csv")
    assert len(cols["t_ms"]) >= 250 and np.all(np.diff(cols["t_ms"]) == 20)


def _start_server(link: Path, speed: str = "5") -> subprocess.Popen[bytes]:
    link.unlink(missing_ok=True)
    env = dict(os.environ)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzydrive_sim.cli",
            "--link",
            str(link),
            "--speed",
            speed,
            "--seed",
            "1",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    deadline = time.monotonic() + 15
    while not link.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            err = proc.stderr.read().decode() if proc.stderr else ""
            proc.kill()
            pytest.fail(f"fuzzydrive sim did not start: {err}")
        time.sleep(0.05)
    return proc


def _stop_server(proc: subprocess.Popen[bytes]) -> None:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


@pytest.mark.slow
def test_pty_server_tools_and_reconnect(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    link = tmp_path / "fdsim"
    server = _start_server(link)
    try:
        assert run_cli(["info", "--port", str(link)]) == 0
        assert "simulator" in capsys.readouterr().out
        assert run_cli(["param", "set", "ki_base", "-1", "--port", str(link)]) == 2
        assert "out of range" in capsys.readouterr().err
        assert run_cli(["param", "set", "ki_base", "0.6", "--port", str(link)]) == 0
        assert run_cli(["param", "get", "ki_base", "--port", str(link)]) == 0
        assert "ki_base = 0.600" in capsys.readouterr().out  # the same robot across connections
        assert run_cli(["monitor", "--port", str(link), "--once"]) == 0
        assert "state=disarmed" in capsys.readouterr().out
        assert (
            run_cli(
                [
                    "run",
                    "--port",
                    str(link),
                    "-t",
                    "circle",
                    "--radius",
                    "0.3",
                    "--speed",
                    "0.3",
                    "-o",
                    str(tmp_path / "run.csv"),
                    "-q",
                ]
            )
            == 0
        )
        cols, _ = read_log(tmp_path / "run.csv")
        assert (cols["traj_state"] == 1).sum() > 250

        out = tmp_path / "gap.csv"
        rc: list[int] = []
        th = threading.Thread(
            target=lambda: rc.append(
                run_cli(["log", "--port", str(link), "-o", str(out), "--duration", "20", "-q"])
            )
        )
        th.start()
        wait_until(lambda: rows_in(out) > 60, "the first rows of the log")
        _stop_server(server)  # the port vanishes
        snapshot = out.read_text()
        server = _start_server(link)  # and comes back on the same --link path
        th.join(40)
        assert rc == [0]
        assert out.read_text().startswith(snapshot)
        cols, meta = read_log(out)
        assert len(meta.gaps) == 1 and meta.end is not None and meta.end["reconnects"] == 1
        seg = cols["segment"].astype(int)
        for s in (0, 1):
            t = cols["t_ms"][seg == s]
            assert len(t) > 50 and np.all(np.diff(t) == 20)
    finally:
        _stop_server(server)

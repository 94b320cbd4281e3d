"""The ports: pty server (subprocess) and sim:// URL give the same robot; reconnects; garbage."""

from __future__ import annotations

import itertools
import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import serial

from fuzzydrive_sim.protocol_sim import URL_PARAMS, parse_sim_url
from fuzzydrive_sim.robot import build_robot
from fuzzydrive_sim.server import PtyServer
from fuzzydrive_sim.urls import register
from tests.waiting import PATIENCE_S, wait_until

from .helpers import (
    CODEC,
    PtyClient,
    circle_commands,
    decode,
    frame,
    named,
    pty_server,
    read_until,
)

register()

N_TLM = 100


def _first(data: bytes, n: int) -> list[bytes]:
    """The first ``n`` TELEMETRY frames (wire bytes) and the HELLO before them."""
    frames = [f + b"\x00" for f in data.split(b"\x00") if f]
    out = []
    for f in frames:
        m = decode(f)
        if m and m[0].name in ("HELLO", "TELEMETRY", "SIM_GROUND_TRUTH"):
            out.append(f)
        if sum(1 for g in out if decode(g)[0].name == "TELEMETRY") >= n:
            break
    return out


@pytest.mark.slow
def test_pty_and_url_serve_the_same_bytes() -> None:
    with serial.serial_for_url("sim://?seed=11&speed=max&disturbance=all", timeout=1) as s:
        url_data = read_until(s, N_TLM)
    with (
        pty_server("--seed", "11", "--speed", "max", "--disturbance", "all") as (_, port),
        PtyClient(port, timeout=1) as p,
    ):
        pty_data = read_until(p, N_TLM)
    a, b = _first(url_data, N_TLM), _first(pty_data, N_TLM)
    assert decode(a[0])[0].name == "HELLO"
    assert len(a) >= 2 * N_TLM
    assert a == b


def test_url_commands_and_virtual_time() -> None:
    with serial.serial_for_url("sim://?seed=1&speed=max", timeout=2.0) as s:
        s.write(circle_commands())
        data = s.read(100000)  # timeout in simulated seconds: 2 s of robot output
        msgs = decode(data)
        tlm = named(msgs, "TELEMETRY")
        assert 99 <= len(tlm) <= 101
        assert [m["msg_id"] for m in named(msgs, "ACK")] == [0x21, 0x11, 0x15, 0x16]
        assert tlm[-1]["state"] == CODEC.enums["SafetyState"]["ARMED"]
        s.timeout = 0
        assert s.in_waiting > 0  # runs a tick when nothing is waiting
        s.reset_input_buffer()
        assert len(s.read(10)) > 0


def test_url_paced_follows_the_wall_clock() -> None:
    with serial.serial_for_url("sim://?speed=1&truth=0", timeout=0.1) as s:
        data, last_start, last_end = _read_for(s, 0.5)
    n = len(named(decode(bytes(data)), "TELEMETRY"))
    # 50 Hz of wall time: the ticks due by the last read (a loaded machine may pause the
    # reader, never the clock), one tick of slack at each end
    assert 50 * last_start - 2 <= n <= 50 * last_end + 2, (n, last_start, last_end)
    assert not named(decode(bytes(data)), "SIM_GROUND_TRUTH")


def _read_for(port: serial.SerialBase, seconds: float) -> tuple[bytes, float, float]:
    """Read for about ``seconds``; the data and when the last read began and ended [s]."""
    t0 = time.monotonic()
    data = bytearray()
    last_start = last_end = 0.0
    while last_end < seconds:
        last_start = time.monotonic() - t0
        data += port.read(4096)
        last_end = time.monotonic() - t0
    return bytes(data), last_start, last_end


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("sim://?sed=1", "unknown parameter 'sed'; valid: " + ", ".join(URL_PARAMS)),
        ("sim://?seed=x", "seed='x' is not an integer"),
        ("sim://?speed=fast", "speed 'fast'"),
        ("sim://?disturbance=windy", "unknown disturbance 'windy'"),
        ("sim://?set=motor.tau_s=0", "motor.tau_s = 0.0: must be in (0, 10] s"),
        ("sim://?truth=yes", "truth='yes'"),
        ("sim://host/x", "takes only ?parameters"),
    ],
)
def test_bad_urls_are_refused(url: str, message: str) -> None:
    with pytest.raises(ValueError) as exc:
        serial.serial_for_url(url)
    assert message in str(exc.value)


def test_parse_url_defaults() -> None:
    o = parse_sim_url("sim://")
    assert o["seed"] == 0 and o["speed"] == 1.0 and o["truth"] is True


@pytest.mark.slow
def test_pty_garbage_link_and_sigterm(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    with pty_server("--speed", "max", "--link", str(link)) as (proc, port):
        assert os.path.realpath(link) == port
        with PtyClient(str(link), timeout=1) as p:
            first = decode(read_until(p, 20))
            assert first[0].name == "HELLO"
            p.write(bytes(range(1, 120)) + b"\x00" + b"\x03\x01\x00")  # garbage
            p.write(frame("STATUS_REQUEST", 5))
            data = decode(read_until(p, 400))
            status = named(data, "STATUS")
            assert status and status[0]["framing_errors"] + status[0]["rx_overruns"] >= 2
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) == 0
        assert not link.exists()


def test_pty_reconnect_sends_hello_again_and_time_goes_on() -> None:
    """Disconnect, reconnect: HELLO again, the robot alive, its time continuing.

    In-process, so that the test can wait until the server has seen each departure (a client
    that returns before the server's next loop is, to the server, one that never left).
    """
    _reconnect_three_times()


def test_a_client_back_as_soon_as_its_departure_is_counted_reads_nothing_old(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The departure was counted before the old session's unread bytes were flushed: a client
    # back in between read their tail first (SIM_GROUND_TRUTH before HELLO, once in ~300
    # runs). A slow flush makes that window wide; the count must still come after it.
    flush = PtyServer._flush_slave

    def slow_flush(self: PtyServer) -> None:
        time.sleep(0.3)
        flush(self)

    monkeypatch.setattr(PtyServer, "_flush_slave", slow_flush)
    _reconnect_three_times()


def _reconnect_three_times() -> None:
    server = PtyServer(build_robot(seed=1), speed=math.inf)
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    try:
        t_last = -1
        for n in range(1, 4):
            with PtyClient(server.port, timeout=1) as p:
                again = decode(read_until(p, 10))
            assert again[0].name == "HELLO"
            tlm = named(again, "TELEMETRY")
            assert tlm[0]["t_ms"] > t_last
            assert all(b["t_ms"] - a["t_ms"] == 20 for a, b in itertools.pairwise(tlm))
            t_last = tlm[-1]["t_ms"]
            wait_until(lambda n=n: server.stats.disconnects == n, f"departure {n} seen")
        assert server.stats.connects == 3
    finally:
        server.stop()
        th.join(PATIENCE_S)
        server.close()


@pytest.mark.slow
def test_pty_max_does_not_run_ahead_of_an_idle_reader() -> None:
    with pty_server("--speed", "max") as (proc, port):
        with PtyClient(port, timeout=1) as p:
            read_until(p, 1)
            time.sleep(1.0)  # unbounded, this would be ~15000 ticks
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(10) == 0
        assert proc.stderr is not None
        summary = proc.stderr.read()
        ticks = int(summary.split("stopped after ")[1].split()[0])
        assert ticks < 600, summary


@pytest.mark.slow
def test_pty_paced_speed_one() -> None:
    with (
        pty_server("--speed", "1") as (_, port),
        PtyClient(port, timeout=0.1) as p,
    ):
        t0 = time.monotonic()
        msgs = decode(read_until(p, 30))
        wall_ms = 1000 * (time.monotonic() - t0)
    assert msgs[0].name == "HELLO"
    t_ms = [int(m["t_ms"]) for m in named(msgs, "TELEMETRY")]
    assert len(t_ms) >= 30 and all(b - a == 20 for a, b in itertools.pairwise(t_ms))
    # paced: the robot's clock never runs ahead of the wall clock (--speed max would deliver
    # 30 ticks in a few milliseconds); one tick of slack for the pacer's granularity
    assert t_ms[-1] - t_ms[0] <= wall_ms + 20, (t_ms[0], t_ms[-1], wall_ms)


@pytest.mark.slow
def test_cli_refuses_bad_robot_file(tmp_path: Path) -> None:
    import subprocess
    import sys

    from .helpers import sim_env

    bad = tmp_path / "bad.toml"
    bad.write_text("[wheels]\nwheelbase = 0.25\n")
    r = subprocess.run(
        [sys.executable, "-m", "fuzzydrive_sim.cli", "--robot", str(bad)],
        capture_output=True,
        text=True,
        env=sim_env(),
        timeout=30,
        check=False,
    )
    assert r.returncode == 2
    assert "unknown key wheels.wheelbase" in r.stderr


def test_a_new_url_robot_does_not_inherit_another_robots_saved_parameters() -> None:
    """Every simulated robot has its own EEPROM; each new one boots fresh.

    Otherwise a PARAM_SAVE through one ``sim://`` robot changed the boot parameters (and
    bytes) of every later robot of the process, e.g. of an experiment's next runs.
    """
    kp = CODEC.schema.param("kp_base")

    def first_bytes() -> bytes:
        with serial.serial_for_url("sim://?seed=5&speed=max", timeout=1) as s:
            return read_until(s, 20)

    before = first_bytes()
    with serial.serial_for_url("sim://?seed=5&speed=max", timeout=1) as s:
        s.write(frame("PARAM_SET", 1, id=kp.id, value=kp.default + 500) + frame("PARAM_SAVE", 2))
        got = named(decode(read_until(s, 10)), "ACK")
        assert {int(m["msg_id"]) for m in got} >= {CODEC.message_def("PARAM_SAVE").id}
    assert first_bytes() == before  # HELLO (params_defaults flag) and telemetry unchanged
    with serial.serial_for_url("sim://?seed=5&speed=max", timeout=1) as s:
        s.write(frame("PARAM_GET", 1, id=kp.id))
        values = named(decode(read_until(s, 5)), "PARAM_VALUE")
        assert values and int(values[0]["value"]) == kp.default


@pytest.mark.parametrize(("truth", "header"), [("0", "no"), ("1", "yes")])
def test_log_header_says_whether_the_simulator_sends_ground_truth(
    tmp_path: Path, truth: str, header: str
) -> None:
    """``sim://?truth=0``: the log must not claim ground truth it does not have."""
    from fuzzydrive.client import Connection
    from fuzzydrive.session.logfile import read_log
    from fuzzydrive.session.recorder import Recorder, record

    path = tmp_path / "t.csv"
    with Connection(f"sim://?seed=1&speed=max&truth={truth}") as conn:
        rec = Recorder(conn, path, reconnect=False)
        rec.start()
        record(conn, rec, 1.0, 5.0)
        rec.finish()
    cols, meta = read_log(path)
    assert meta.header["ground_truth"] == header
    assert len(cols["t_ms"]) >= 50
    assert np.isfinite(cols["gt_x_um"]).all() == (truth == "1")

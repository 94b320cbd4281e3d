"""Processor in the loop: the firmware ELF in simavr around the simulator's plant.

The central test runs `fuzzydrive run` twice, on ``sim://`` (the host-built core) and on
``simavr://`` (the AVR build in simavr), same seed, disturbance, controller and scenario, and
compares the two logs row by row with `fuzzydrive compare`: every column must agree but the host
clock and the execution times, which only the AVR measures.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import serial

from fuzzydrive.cli import main as fuzzydrive
from fuzzydrive.tools.logfile import read_log
from fuzzydrive_sim.camera import PoseFeedback
from fuzzydrive_sim.compare import compare_logs
from fuzzydrive_sim.pil import PilRobot, build_pil_robot
from fuzzydrive_sim.simavr import SimAVR, SimAVRError
from fuzzydrive_sim.urls import register

from ..firmware.conftest import make
from .helpers import CODEC, ROOT, circle_commands, decode, named, read_until, sim_env

register()


@pytest.fixture(scope="module")
def elf() -> Path:
    make("harness")
    make("firmware-elf")
    return ROOT / "build" / "firmware" / "firmware.elf"


def _run(url: str, controller: str, out: Path) -> None:
    code = fuzzydrive(
        [
            "run",
            "--port",
            url,
            "--trajectory",
            "circle",
            "--offset-y",
            "-0.22",
            "--controller",
            controller,
            "-o",
            str(out),
            "-q",
        ]
    )
    assert code == 0, f"fuzzydrive run on {url} exited {code}"


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["pid", "hybrid"])
def test_sil_and_pil_logs_are_identical_but_for_execution_times(
    elf: Path, tmp_path: Path, controller: str
) -> None:
    sil, pil = tmp_path / "sil.csv", tmp_path / "pil.csv"
    _run("sim://?seed=3&speed=max&disturbance=all", controller, sil)
    _run(f"simavr://?elf={elf}&seed=3&speed=max&disturbance=all", controller, pil)
    res = compare_logs(sil, pil)
    assert res.identical, res.as_dict()
    assert res.ignored == ["host_time_s", "exec_us", "exec_max_us"]
    assert "gt_x_um" in res.columns and "pwm_l" in res.columns and not res.only_a + res.only_b
    # The comparison is not vacuous: a whole circle from the 0.22 m offset, tracked, >= 15 s,
    # the robot moving and disturbed (slip, bias, noise: odometry and truth part), ...
    c, meta = read_log(pil)
    assert meta.header["hello"].endswith("flags params_defaults,simulator")
    assert len(c["t_ms"]) >= 750 and c["t_ms"][-1] - c["t_ms"][0] >= 15_000
    assert int(c["traj_state"][-1]) == int(CODEC.enums["TrajectoryState"]["DONE"])
    assert np.ptp(c["x_mm"]) > 900 and np.ptp(c["y_mm"]) > 900
    assert abs(c["e_y_mm"][-50:]).max() <= 10
    gap = np.hypot(c["gt_x_um"] / 1000 - c["x_mm"], c["gt_y_um"] / 1000 - c["y_mm"])
    assert gap[-1] > 20  # the truth drifts from the odometry under `all`
    # ... and the execution times are the AVR's: measured, nonzero, and 0 in the SIL.
    moving = c["traj_state"] == int(CODEC.enums["TrajectoryState"]["RUNNING"])
    assert (c["exec_us"][moving] > 100).all() and (c["exec_us"][moving] < 20_000).all()
    s, _ = read_log(sil)
    assert np.nan_to_num(s["exec_us"]).max() == 0
    # Only those columns differ when nothing is ignored.
    every = compare_logs(sil, pil, ignore=())
    assert set(every.differing_columns) <= {"host_time_s", "exec_us", "exec_max_us"}
    assert every.differing_columns["exec_us"] > 700


@pytest.mark.slow
def test_a_robot_with_its_own_geometry_is_the_same_on_both_engines(
    elf: Path, tmp_path: Path
) -> None:
    """A 65 mm / 180 mm robot: its geometry is in the EEPROM the firmware boots with (PIL) as
    in the SIL's; the logs agree row for row, and the odometry is the robot's."""
    robot = tmp_path / "small.toml"
    robot.write_text("[wheels]\ndiameter_mm = 65\nwheelbase_mm = 180\n")
    logs = []
    for scheme, extra in (("sim", ""), ("simavr", f"elf={elf}&")):
        out = tmp_path / f"{scheme}.csv"
        url = f"{scheme}://?{extra}seed=2&speed=max&disturbance=odobias&robot={robot}"
        code = fuzzydrive(
            ["run", "--port", url, "--trajectory", "line", "--length", "0.6", "-o", str(out), "-q"]
        )
        assert code == 0
        logs.append(out)
    res = compare_logs(*logs)
    assert res.identical, res.as_dict()
    c, meta = read_log(logs[1])
    assert "params_defaults" not in meta.header["hello"]  # booted on the stored geometry
    assert abs(c["x_mm"][-1] - 600) < 30 and abs(c["gt_x_um"][-1] / 1000 - 600) < 60


def _small_log(tmp_path: Path, seed: int) -> Path:
    out = tmp_path / f"line{seed}.csv"
    code = fuzzydrive(
        [
            "run",
            "--port",
            f"sim://?seed={seed}&speed=max&disturbance=all",
            "--trajectory",
            "line",
            "--length",
            "0.3",
            "-o",
            str(out),
            "-q",
        ]
    )
    assert code == 0
    return out


def test_compare_prints_the_first_differing_row_and_column(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = _small_log(tmp_path, 1)
    assert fuzzydrive(["compare", str(a), str(_small_log(tmp_path, 1))]) == 0
    assert capsys.readouterr().out.startswith("identical: ")
    # one cell changed, a row removed
    lines = a.read_text().splitlines()
    header = lines[0].split(",")
    data = [i for i, line in enumerate(lines) if not line.startswith("#")][1:]
    row = data[40]
    cells = lines[row].split(",")
    col = header.index("v_cmd_r_mm_s")
    cells[col] = str(int(cells[col]) + 1)
    lines[row] = ",".join(cells)
    del lines[data[-1]]
    b = tmp_path / "b.csv"
    b.write_text("\n".join(lines) + "\n")
    assert fuzzydrive(["compare", str(a), str(b)]) == 1
    out = capsys.readouterr().out
    t_ms = cells[header.index("t_ms")]
    assert f"first difference: row 41 (t_ms {t_ms}), column v_cmd_r_mm_s" in out
    assert "1 of" in out and f"row counts differ: {len(data)} in" in out
    # another seed differs from its first noisy tick on
    assert compare_logs(a, _small_log(tmp_path, 2)).first is not None


def test_compare_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "x.csv"
    bad.write_text("# not a log\n")
    assert fuzzydrive(["compare", str(bad), str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fuzzydrive compare: error:")


# ---- the bridge ------------------------------------------------------------------------------


@pytest.fixture()
def pil(elf: Path) -> Iterator[PilRobot]:
    r = build_pil_robot(elf=elf, seed=5, disturbance="all")
    yield r
    r.close()


@pytest.mark.slow
def test_the_firmware_reads_the_plants_counts_and_drives_its_duties(pil: PilRobot) -> None:
    """Tick by tick: the odometry the ELF reports follows the plant's encoder counts, and the
    duties the plant read from the pins are the PWM the firmware reports."""
    msgs = decode(pil.take_boot())
    # one command a tick, as a host that waits for each ACK sends them
    commands = circle_commands().split(b"\x00")[:-1]
    pwm_seen = []
    for k in range(150):
        if k < len(commands):
            pil.receive(commands[k] + b"\x00")
        out = decode(pil.tick())
        msgs += out
        for m in named(out, "TELEMETRY_DIAG"):
            pwm_seen.append(((m["pwm_l"], m["pwm_r"]), pil.last_pwm))
    assert named(msgs, "HELLO")[0]["flags"] & 2  # marked simulator: ground truth follows
    diag = named(msgs, "TELEMETRY_DIAG")
    assert pwm_seen and all(a == b for a, b in pwm_seen)
    assert max(abs(d["pwm_l"]) for d in diag) > 30
    gt, tlm = named(msgs, "SIM_GROUND_TRUTH"), named(msgs, "TELEMETRY")
    assert [g["t_ms"] for g in gt] == [t["t_ms"] for t in tlm] == [20 * k for k in range(150)]
    assert pil.plant.x_m > 0.2  # it drove
    assert len(named(msgs, "ACK")) == len(commands)


@pytest.mark.slow  # simavr
def test_scheduled_quadrature_edges_come_at_their_cycles(elf: Path) -> None:
    with SimAVR(elf) as s:
        s.quad_config(0, "D2", "D4")
        s.quad_set_phase(0, 2)
        assert (s.pin_get("D2"), s.pin_get("D4")) == (1, 1)
        s.watch_pin("D2")
        t0 = s.cycle + 1000
        s.quad_schedule(0, [t0, t0 + 500, t0 + 900, t0 + 5000], [1, 1, -1, -1])
        assert s.quad_scheduled(0) == 4
        s.run(10_000)
        assert s.quad_scheduled(0) == 0 and s.quad_edges(0) == 0
        # phase 2 (1,1) -> 3 (0,1): A falls; -> 0 (0,0): B; back to 3: B; back to 2: A rises
        edges = s.edges()
        assert [lv for _, lv in edges] == [0, 1]
        assert abs(edges[0][0] - t0) <= 4 and abs(edges[1][0] - (t0 + 5000)) <= 4
        with pytest.raises(SimAVRError, match="out of order"):
            s.quad_schedule(0, [s.cycle + 10, s.cycle + 5], [1, 1])
        with pytest.raises(SimAVRError, match="out of order"):
            s.quad_schedule(0, [s.cycle - 1], [1])


# ---- the interfaces --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("simavr://?seed=-1", "seed"),
        ("simavr://?bogus=1", "valid: elf, seed"),
        ("simavr://?elf=a&elf=b", "'elf' given 2 times"),
        ("simavr://host/path", r"only \?parameters"),
    ],
)
def test_bad_simavr_urls_are_refused(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        serial.serial_for_url(url)


@pytest.mark.slow  # needs the harness library
def test_simavr_url_without_elf_is_one_serial_error(elf: Path, tmp_path: Path) -> None:
    with pytest.raises(serial.SerialException, match="no such ELF"):
        serial.serial_for_url(f"simavr://?elf={tmp_path / 'none.elf'}")


def _simavr_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fuzzydrive", "simavr", *args],
        capture_output=True,
        text=True,
        env=sim_env(),
        timeout=60,
        check=False,
    )


@pytest.mark.slow  # simavr / subprocesses
def test_simavr_cli_refuses_what_it_cannot_simulate(elf: Path, tmp_path: Path) -> None:
    for args, message in (
        (("--elf", str(tmp_path / "none.elf")), "no such ELF"),
        (("--elf", str(elf), "--set", "encoder.decoding=2"), "reports x1 counts"),
        (("--elf", str(elf), "--set", "driver.type=tb6612"), "drives a l298n"),
        (("--elf", str(elf), "--duration", "1"), "--bare only"),
    ):
        proc = _simavr_cli(*args)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr


@pytest.mark.slow
def test_simavr_cli_serves_the_plant_on_a_pty_as_the_url_does(elf: Path) -> None:
    with serial.serial_for_url(f"simavr://?elf={elf}&seed=7&speed=max", timeout=1) as s:
        url_data = read_until(s, 60)
    cmd = [sys.executable, "-m", "fuzzydrive", "simavr", "--elf", str(elf), "--seed", "7"]
    proc = subprocess.Popen(
        [*cmd, "--speed", "max"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=sim_env(),
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/pts/"), proc.stderr.read() if proc.stderr else ""
        with serial.Serial(port, 115200, timeout=1, exclusive=True) as p:
            pty_data = read_until(p, 60)
    finally:
        proc.terminate()
        proc.wait(10)
    a = [m for m in decode(url_data) if m.name in ("TELEMETRY", "SIM_GROUND_TRUTH")][:100]
    b = [m for m in decode(pty_data) if m.name in ("TELEMETRY", "SIM_GROUND_TRUTH")][:100]
    assert len(a) == 100 and [m.fields for m in a] == [m.fields for m in b]
    assert decode(pty_data)[0].name == "HELLO"


# ---- the experiment on either engine ---------------------------------------------------------


@pytest.mark.slow
def test_experiment_on_avr_has_the_sil_figures_and_real_execution_times(
    elf: Path, tmp_path: Path
) -> None:
    from fuzzydrive.experiment.core import Plan, run_experiment
    from fuzzydrive.experiment.scenarios import make_scenarios

    aggs, runs = {}, {}
    for engine in ("sil", "avr"):
        plan = Plan(
            make_scenarios("circle", 0.2, 0.22),
            ["pid", "hybrid"],
            ["all"],
            [1],
            tmp_path / engine,
            engine=engine,
            elf=str(elf) if engine == "avr" else None,
        )
        agg, results = run_experiment(plan, jobs=1, progress=None)
        assert all(r.ok for r in results), [r.error for r in results]
        scheme = "simavr://" if engine == "avr" else "sim://"
        assert all(r.spec.url.startswith(scheme) for r in results)
        aggs[engine] = agg
        runs[engine] = {r.spec.key(): r.metrics for r in results}
    sil, avr = aggs["sil"], aggs["avr"]
    assert avr["config"]["engine"] == "avr" and "simavr://" in avr["config"]["port"]
    # the same tracking figures, run by run (the logs are the same row for row) ...
    assert runs["sil"].keys() == runs["avr"].keys() and len(runs["sil"]) == 2
    for k, ms in runs["sil"].items():
        tracking = {m: v for m, v in ms.items() if not m.startswith("exec_")}
        assert len(tracking) > 10 and "gt_avg_error_cm" in tracking
        for m, v in tracking.items():
            w = runs["avr"][k][m]
            assert v == w or bool(np.isnan(v) and np.isnan(w)), (k, m, v, w)
    # ... and the execution-time row filled from the AVR's own measurement
    for c in ("pid", "hybrid"):
        assert sil["exec_time"][c]["exec_us_mean"] is None
        ex = avr["exec_time"][c]
        assert 100 < ex["exec_us_mean"] <= ex["exec_us_worst"] < 20_000


def test_the_camera_feeds_the_firmware_elf(elf: Path) -> None:
    """The overhead camera's POSE_FIX frames reach the AVR build through its UART."""
    r = build_pil_robot(elf=elf, seed=1, pose_feedback=PoseFeedback())
    try:
        r.take_boot()
        r.receive(CODEC.encode_frame("PARAM_SET", 0, id=CODEC.schema.param("pose_gain").id,
                                     value=200))  # fmt: skip
        diags = named(decode(r.run(2.02)), "TELEMETRY_DIAG")
        assert r.camera is not None and r.camera.sent == 20
        assert diags[-1]["pose_fixes"] == 20 and diags[-1]["pose_rejects"] == 0
    finally:
        r.close()

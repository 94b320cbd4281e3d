"""The simulated robot: the firmware core in the loop, boot, determinism, truth, garbage."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

from fuzzydrive_sim.robot import SimRobot, build_robot

from .helpers import CODEC, E, circle_commands, decode, frame, line_commands, named


def test_boots_disarmed_with_hello_flagged_simulator() -> None:
    r = build_robot(seed=1)
    hello = decode(r.take_boot())
    assert [m.name for m in hello] == ["HELLO"]
    assert hello[0]["flags"] & int(E["HelloFlags"]["SIMULATOR"])
    assert hello[0]["loop_rate_hz"] == 50
    msgs = decode(r.run(1.0))
    tlm = named(msgs, "TELEMETRY")
    assert len(tlm) == 50
    assert all(m["state"] == E["SafetyState"]["DISARMED"] for m in tlm)
    diag = named(msgs, "TELEMETRY_DIAG")
    assert len(diag) == 2  # the first tick's and the 25th's
    assert all(m["pwm_l"] == 0 and m["pwm_r"] == 0 for m in diag)
    assert r.plant.pose() == (0.0, 0.0, 0.0)


def test_ground_truth_follows_each_telemetry_at_the_same_instant() -> None:
    r = build_robot(seed=2, disturbance="nominal")
    r.receive(circle_commands())
    msgs = decode(r.run(4.0))
    pairs = [
        (a, b)
        for a, b in itertools.pairwise(msgs)
        if a.name == "TELEMETRY" and b.name == "SIM_GROUND_TRUTH"
    ]
    # 200 ticks; the first tick's TELEMETRY does not fit the TX ring behind the replies to the
    # start-up burst (HELLO, four ACKs, PARAM_VALUE, TELEMETRY_DIAG) and is dropped, counted
    assert len(pairs) == 199
    assert named(msgs, "TELEMETRY_DIAG")[-1]["dropped_tx"] == 1
    for tlm, gt in pairs:
        assert gt["t_ms"] == tlm["t_ms"]
        # nominal robot: odometry and truth agree to a few mm
        assert abs(gt["x_um"] / 1000 - tlm["x_mm"]) < 5
        assert abs(gt["y_um"] / 1000 - tlm["y_mm"]) < 5
    assert max(abs(t["y_mm"]) for t, _ in pairs) > 100  # it did drive the circle


def test_same_seed_gives_identical_bytes() -> None:
    def run(seed: int) -> bytes:
        r = build_robot(seed=seed, disturbance="all")
        r.receive(circle_commands())
        return r.take_boot() + r.run(6.0)

    a, b, c = run(5), run(5), run(6)
    assert a == b
    assert a != c


def test_garbage_is_counted_and_ignored() -> None:
    r = build_robot(seed=3)
    r.take_boot()
    bad_crc = bytearray(frame("DISARM", 7))
    bad_crc[3] ^= 0xFF
    garbage = (
        bytes(range(1, 200))
        + b"\x00"  # longer than any frame: an overrun
        + b"\x05\x11\x22\x33\x44\x55\x00"  # a COBS block running past the end
        + bytes(bad_crc)
        + b"\x00\x00"  # idle delimiters: not errors
    )
    r.receive(garbage)
    r.receive(circle_commands())
    r.receive(frame("STATUS_REQUEST", 9))
    msgs = decode(r.run(1.0))
    status = named(msgs, "STATUS")
    assert len(status) == 1
    st = status[0]
    assert (st["rx_overruns"], st["framing_errors"], st["crc_errors"]) == (1, 1, 1)
    acks = named(msgs, "ACK")
    assert [a["msg_id"] for a in acks] == [0x21, 0x11, 0x15, 0x16]
    assert named(msgs, "TELEMETRY")[-1]["state"] == E["SafetyState"]["ARMED"]


def test_hello_on_request() -> None:
    r = build_robot()
    r.take_boot()
    r.request_hello()
    assert next(m.name for m in decode(r.run(0.02))) == "HELLO"


def test_uart_budget_per_tick() -> None:
    r = build_robot(overrides=["sim.ground_truth=false"])
    assert r.tick_budget == 115200 // 10 // 50
    for _ in range(20):
        assert len(r.tick()) <= r.tick_budget + len(r.take_boot())


def test_straight_line_with_one_percent_diameter_error_drifts_as_geometry_predicts() -> None:
    """The controller keeps the odometry on the line; the truth curves away.

    With the right wheel 1 % larger than nominal and the encoders turning alike, the true heading
    grows as eps * s / b (s: distance by odometry) and the lateral offset as eps s^2 / (2 b).
    """
    eps = 0.01
    r = build_robot(seed=4, disturbance="nominal", overrides=[f"wheels.diameter_error_right={eps}"])
    r.receive(line_commands(length_mm=2000, speed_mm_s=200))
    msgs = decode(r.run(12.0))
    tlm = named(msgs, "TELEMETRY")[-1]
    gt = named(msgs, "SIM_GROUND_TRUTH")[-1]
    s = tlm["x_mm"] / 1000.0
    assert s == pytest.approx(2.0, abs=0.02)
    assert abs(tlm["y_mm"]) <= 3  # odometry: on the line
    b = r.params.wheels.wheelbase_mm / 1000.0
    theta_pred = eps * s / b  # exact for equal wheel rotations (see the plant test)
    y_pred = eps * s * s / (2 * b)
    assert gt["theta_urad"] / 1e6 == pytest.approx(theta_pred, rel=0.05)
    assert gt["y_um"] / 1e6 == pytest.approx(y_pred, rel=0.05)
    assert math.isclose(r.plant.pose()[2], gt["theta_urad"] / 1e6, abs_tol=0.01)


def test_core_is_the_native_firmware_core() -> None:
    from fuzzydrive.native import Core

    assert isinstance(SimRobot().core, Core)


def test_ground_truth_message_is_simulator_only() -> None:
    mdef = CODEC.message_def("SIM_GROUND_TRUTH")
    assert 0xE0 <= mdef.id <= 0xFE


def test_robot_file_geometry_configures_the_firmware(tmp_path: Path) -> None:
    """A robot with other wheels, wheelbase and encoders boots with the firmware set for it.

    The firmware's odometry uses its own wheel_diameter / wheelbase / encoder_cpr; a robot file
    describing another robot must configure them (as a robot's owner does once, PARAM_SAVE),
    else a `nominal` run drifts by the ratio of the diameters (65/85: 47 cm over a 2 m line).
    """
    from fuzzydrive.client.params import lookup
    from fuzzydrive.experiment.runner import RunSpec, run_one
    from fuzzydrive.experiment.scenarios import make_scenarios

    robot = tmp_path / "small.toml"
    robot.write_text(
        'name = "small"\n[wheels]\ndiameter_mm = 65.0\nwheelbase_mm = 180.0\n'
        "[encoder]\nppr = 500\ndecoding = 2\n"
    )
    r = build_robot(str(robot), seed=1)
    assert r.core.param_get(lookup("wheel_diameter").id) == 65_000  # type: ignore[attr-defined]
    assert r.core.param_get(lookup("wheelbase").id) == 180_000  # type: ignore[attr-defined]
    assert r.core.param_get(lookup("encoder_cpr").id) == 1000  # type: ignore[attr-defined]
    (sc,) = make_scenarios("line")
    res = run_one(RunSpec(sc, "pid", 1, "nominal", tmp_path / "l.csv", robot=str(robot)))
    assert res.ok, res.error
    # nominal = exact geometry: the truth follows the odometry (quantisation only)
    assert res.metrics["gt_final_error_cm"] < 2.0
    assert abs(res.metrics["gt_avg_error_cm"] - res.metrics["odo_avg_error_cm"]) < 0.5


def test_default_robot_still_boots_on_default_parameters() -> None:
    hello = decode(build_robot(seed=1).take_boot())[0]
    assert hello["flags"] & int(E["HelloFlags"]["PARAMS_DEFAULTS"])


def test_a_configured_robot_keeps_its_eeprom_to_itself(tmp_path: Path) -> None:
    """Other cores of the process (a bare Core, the next robot) do not boot with its geometry,
    and its own PARAM_LOAD still finds it."""
    from fuzzydrive.client.params import lookup
    from fuzzydrive.native import Core

    robot = tmp_path / "small.toml"
    robot.write_text("[wheels]\ndiameter_mm = 65.0\n")
    r = build_robot(str(robot), seed=1)
    wd = lookup("wheel_diameter").id
    assert Core(simulator=False).param_get(wd) == 85_000
    assert build_robot(seed=1).core.param_get(wd) == 85_000  # type: ignore[attr-defined]
    r.take_boot()
    r.receive(frame("PARAM_RESET", 1) + frame("PARAM_LOAD", 2))
    acks = named(decode(r.run(0.1)), "ACK")
    assert len(acks) == 2
    assert r.core.param_get(wd) == 65_000  # type: ignore[attr-defined]

"""Bring-up support in the core: MOTOR_TEST (open loop), the wiring parameters, the square."""

from __future__ import annotations

import math

import pytest

from fuzzydrive.protocol import DEFAULT as CODEC

from .helpers import IdealPlant, Session, param_id

KIND = CODEC.enums["TrajectoryKind"]
TSTATE = CODEC.enums["TrajectoryState"]


def armed() -> Session:
    s = Session()
    # no host traffic during these runs: the host timeout (1 s by default) would disarm
    assert s.reply("PARAM_SET", id=param_id("host_timeout"), value=0).name == "ACK"
    s.read()
    s.core.step(0, 0)
    assert s.reply("ARM").name == "ACK"
    return s


def test_motor_test_drives_open_loop_for_its_duration_then_stops() -> None:
    s = armed()
    assert s.reply("MOTOR_TEST", left_duty=90, right_duty=-40, duration_ms=100).name == "ACK"
    st = s.core.state()
    assert st["traj_kind"] == KIND["MOTOR_TEST"] and st["traj_state"] == TSTATE["RUNNING"]
    outs = [s.core.step(0, 0) for _ in range(7)]
    assert outs[:5] == [(90, -40)] * 5  # 100 ms = 5 ticks, whatever the encoders say
    assert outs[5:] == [(0, 0)] * 2
    assert s.core.state()["traj_state"] == TSTATE["DONE"]
    assert s.core.state()["state"] == 1  # still armed


def test_motor_test_is_refused_when_disarmed_or_beyond_pwm_limit() -> None:
    s = Session()
    assert s.reply("MOTOR_TEST", left_duty=50, right_duty=0, duration_ms=100)["code"] == 6
    s = armed()
    assert s.reply("PARAM_SET", id=param_id("pwm_limit"), value=120).name == "ACK"
    s.read()
    assert s.reply("MOTOR_TEST", left_duty=121, right_duty=0, duration_ms=100)["code"] == 4


def test_disarm_ends_a_motor_test_at_once() -> None:
    s = armed()
    s.reply("MOTOR_TEST", left_duty=90, right_duty=90, duration_ms=2000)
    assert s.core.step(0, 0) == (90, 90)
    s.reply("DISARM")
    assert s.core.step(0, 0) == (0, 0)
    assert s.core.state()["traj_state"] == TSTATE["ABORTED"]


@pytest.mark.parametrize(
    ("wiring", "out"),
    [
        ({}, (90, -40)),
        ({"motors_swapped": 1}, (-40, 90)),
        ({"motor_left_reversed": 1}, (-90, -40)),
        ({"motor_right_reversed": 1}, (90, 40)),
        ({"motors_swapped": 1, "motor_left_reversed": 1}, (-40, -90)),
    ],
)
def test_motor_wiring_parameters_map_the_wheels_to_the_outputs(
    wiring: dict[str, int], out: tuple[int, int]
) -> None:
    s = armed()
    for name, value in wiring.items():
        assert s.reply("PARAM_SET", id=param_id(name), value=value).name == "ACK"
    s.read()
    s.reply("MOTOR_TEST", left_duty=90, right_duty=-40, duration_ms=100)
    assert s.core.step(0, 0) == out
    assert (s.core.state()["pwm_l"], s.core.state()["pwm_r"]) == (90, -40)  # the wheels' duties


@pytest.mark.parametrize(
    ("wiring", "inputs"),
    [
        ({}, (30, 10)),
        ({"encoders_swapped": 1}, (10, 30)),
        ({"encoder_left_reversed": 1}, (-30, 10)),
        ({"encoder_right_reversed": 1}, (30, -10)),
    ],
)
def test_encoder_wiring_parameters_map_the_inputs_to_the_wheels(
    wiring: dict[str, int], inputs: tuple[int, int]
) -> None:
    """The left wheel turned 30 counts, the right 10, seen through each wiring: the odometry
    must see the same wheels once the parameter says how they are wired."""
    s = Session()
    for name, value in wiring.items():
        assert s.reply("PARAM_SET", id=param_id(name), value=value).name == "ACK"
    s.read()
    s.core.step(1000, -500)  # arbitrary counts at the start: only increments count
    s.core.step(1000 + inputs[0], -500 + inputs[1])
    st = s.core.state()
    # 30 + 10 counts of 0.742 mm: forward 14.8 mm, turned left
    assert st["x_mm_q10"] / 1024 == pytest.approx(20 * math.pi * 85 / 360, abs=0.6)
    assert st["theta_b32"] < 2**31  # a left (positive) turn


def test_a_wiring_change_does_not_make_the_odometry_jump() -> None:
    s = Session()
    s.core.step(500, 500)
    s.core.step(510, 510)
    x = s.core.state()["x_mm_q10"]
    assert x > 0
    s.reply("PARAM_SET", id=param_id("encoder_left_reversed"), value=1)
    s.core.step(510, 510)  # no motion: no change, whatever the new sign
    assert s.core.state()["x_mm_q10"] == x
    assert s.core.state()["state"] != 3  # no encoder fault


def test_the_square_drives_four_sides_with_turns_in_place_and_closes() -> None:
    s = armed()
    plant = IdealPlant(s.core)
    fields = {
        "kind": int(KIND["SQUARE"]), "speed_mm_s": 200, "radius_mm": 0, "length_mm": 500,
        "direction": 1, "laps": 1, "duration_ms": 0, "offset_x_mm": 0, "offset_y_mm": 0,
        "offset_heading_mrad": 0,
    }  # fmt: skip
    assert s.reply("START_TRAJECTORY", **fields).name == "ACK"
    corners = set()
    for _ in range(50 * 30):
        st = plant.tick()
        if st["traj_state"] != TSTATE["RUNNING"]:
            break
        rx, ry = st["ref_x_mm_q10"] / 1024, st["ref_y_mm_q10"] / 1024
        if st["ref_v_mm_s_q10"] == 0:  # turning in place: the reference stands at a corner
            corners.add((round(rx), round(ry)))
    assert st["traj_state"] == TSTATE["DONE"]
    assert corners == {(500, 0), (500, 500), (0, 500), (0, 0)}
    x, y = st["x_mm_q10"] / 1024, st["y_mm_q10"] / 1024
    assert math.hypot(x, y) < 20  # back where it started, to 2 cm (ideal plant)

"""The kanayama (3) and alg2 (4) controller modes on the host build of the core."""

from __future__ import annotations

import math

import pytest

from fuzzydrive.protocol import DEFAULT as CODEC

from .helpers import IdealPlant, Session, param_id

CIRCLE = {"kind": 2, "speed_mm_s": 200, "radius_mm": 500, "length_mm": 0, "direction": 1,
          "laps": 0, "duration_ms": 0, "offset_x_mm": 0, "offset_heading_mrad": 0}  # fmt: skip
MODES = CODEC.schema.enums["ControllerMode"].by_name()


def _run(mode: str, seconds: float = 20.0, speed: int = 200) -> list[dict[str, int]]:
    s = Session()
    assert s.reply("PARAM_SET", id=param_id("host_timeout"), value=0).name == "ACK"
    assert s.reply("SET_MODE", controller=MODES[mode], inner=0).name == "ACK"
    plant = IdealPlant(s.core)
    assert s.reply("ARM").name == "ACK"
    fields = {**CIRCLE, "speed_mm_s": speed, "offset_y_mm": -220}
    assert s.reply("START_TRAJECTORY", **fields).name == "ACK"
    return [plant.tick() for _ in range(round(50 * seconds))]


def test_mode_values_are_the_fixed_interface() -> None:
    assert {k: MODES[k] for k in ("pid", "flc", "hybrid", "kanayama", "alg2")} == {
        "pid": 0, "flc": 1, "hybrid": 2, "kanayama": 3, "alg2": 4}  # fmt: skip
    assert CODEC.schema.param("controller_mode").max == 4


def test_an_unknown_mode_is_refused() -> None:
    s = Session()
    mid = CODEC.message_def("SET_MODE").id
    s.core.feed(CODEC.frame_raw(mid, 3, bytes([5, 0])))
    assert [(m.name, m["code"].name) for m in s.read()] == [("NACK", "BAD_ENUM")]


def test_kanayama_closes_the_offset() -> None:
    errs = [abs(st["ey_mm_q10"]) / 1024 for st in _run("kanayama")]
    assert errs[0] > 200
    assert max(errs[-250:]) < 20


@pytest.mark.parametrize("speed", [100, 256, 400])
def test_kanayama_scales_the_lateral_gain_with_the_path_speed(speed: int) -> None:
    s = Session()
    assert s.reply("SET_MODE", controller=MODES["kanayama"], inner=0).name == "ACK"
    assert s.reply("ARM").name == "ACK"
    fields = {**CIRCLE, "speed_mm_s": speed, "offset_y_mm": -220}
    assert s.reply("START_TRAJECTORY", **fields).name == "ACK"
    s.core.step(0, 0)
    tlm = [m for m in s.read() if m.name == "TELEMETRY"][-1]
    kp_base = CODEC.schema.param("kp_base").default / 1000
    assert tlm["dkp_milli"] / 1000 == pytest.approx(speed / 256, abs=2e-3)
    assert tlm["kp_milli"] / 1000 == pytest.approx(kp_base * speed / 256, abs=5e-3)
    assert tlm["dki_milli"] == 1000 and tlm["dkd_milli"] == 1000  # ki, kd as the PID's


def test_alg2_cannot_remove_the_start_offset() -> None:
    """No outer loop: the wheels follow the path's own twist and the 22 cm offset stays."""
    states = _run("alg2")
    # the offset is a translation of the whole path: it turns in the robot frame with the robot
    # (e_y crosses 0 as e_x takes it), its length stays
    errs = [math.hypot(st["ex_mm_q10"], st["ey_mm_q10"]) / 1024 for st in states]
    assert min(errs) > 150  # never closer than 15 cm (the PID closes it to < 2 cm)
    assert all(st["omega_fb_q15"] == 0 for st in states)
    # the scheduling is the wheels': the outer gains are zero, the factors move
    assert {st["kp_q12"] for st in states} == {0}
    assert len({st["fkp_q13"] for st in states}) > 10

"""POSE_FIX and the new controller modes on the firmware ELF in simavr (the AVR build)."""

from __future__ import annotations

import math

import pytest

from fuzzydrive.protocol import DEFAULT

from .fwlink import FwLink

pytestmark = pytest.mark.slow  # simavr

RESET = int(DEFAULT.schema.enums["PoseFixFlags"].by_name()["reset"])


def _fix(fw: FwLink, x_mm: int, y_mm: int, theta_rad: float, *, flags: int = 0) -> None:
    th = (round(theta_rad * 32768 / math.pi) + 32768) % 65536 - 32768
    fw.send("POSE_FIX", x_mm=x_mm, y_mm=y_mm, theta_b16=th, age_ms=60, flags=flags)


def test_pose_fix_on_the_avr(fw: FwLink) -> None:
    fw.set_param("diag_divider", 1)
    fw.run_ms(300)  # the odometry history fills
    _fix(fw, 1234, -567, 1.0, flags=RESET)  # adopted outright, whatever the gain
    fw.run_ms(40)
    fw.messages.clear()
    t = fw.telemetry()
    assert (t["x_mm"], t["y_mm"]) == (1234, -567)
    assert t["theta_mrad"] == pytest.approx(1000, abs=1)
    fw.set_param("pose_gain", 500)
    fw.set_param("pose_gate", 250)
    _fix(fw, 1334, -567, 1.0)  # 100 mm ahead: half of it
    _fix(fw, 1234 + 400, -567, 1.0)  # 400 mm off: rejected
    fw.run_ms(40)
    fw.messages.clear()
    t = fw.telemetry()
    assert (t["x_mm"], t["y_mm"]) == (1284, -567)
    d = fw.diag()
    assert (d["pose_fixes"], d["pose_rejects"]) == (2, 1)
    # a stream: no ACK for any of them
    assert not any(m.name == "ACK" and m["msg_id"] == 0x1A for m in fw.messages)


@pytest.mark.parametrize("mode", ["kanayama", "alg2"])
def test_new_modes_run_on_the_avr(fw: FwLink, mode: str) -> None:
    value = int(DEFAULT.schema.enums["ControllerMode"].by_name()[mode])
    fw.ack("SET_MODE", controller=value, inner=0)
    fw.without_encoders()
    fw.ack("ARM")
    fw.ack(
        "START_TRAJECTORY", kind=2, speed_mm_s=256, radius_mm=500, length_mm=0, direction=1,
        laps=0, duration_ms=0, offset_x_mm=0, offset_y_mm=-220, offset_heading_mrad=0,
    )  # fmt: skip
    fw.run_ms(60)
    fw.messages.clear()
    t = fw.telemetry()
    d = fw.diag()
    assert d["controller"] == value
    if mode == "kanayama":  # K_p times v_r / 256 mm/s = 1.0 here: the base gain
        assert t["dkp_milli"] == 1000 and t["kp_milli"] == pytest.approx(2000, abs=2)
    else:  # no outer loop: zero outer gains, scheduled factors
        assert t["kp_milli"] == 0 and t["dkp_milli"] != 1000

"""START_TRAJECTORY's offset fields: the path's origin relative to the robot, in its frame."""

from __future__ import annotations

import math

import pytest

from .helpers import IdealPlant, Session, param_id

CIRCLE = {"kind": 2, "speed_mm_s": 200, "radius_mm": 500, "length_mm": 0, "direction": 1,
          "laps": 0, "duration_ms": 0}  # fmt: skip


def _start(s: Session, **offset: int) -> dict[str, int]:
    assert s.reply("ARM").name == "ACK"
    fields = {"offset_x_mm": 0, "offset_y_mm": 0, "offset_heading_mrad": 0, **offset}
    assert s.reply("START_TRAJECTORY", **CIRCLE, **fields).name == "ACK"
    s.core.step(0, 0)
    return s.core.state()


def test_lateral_offset_is_the_initial_cross_track_error() -> None:
    # The path 220 mm to the robot's right: e_y = -220 mm (positive = path to the left).
    st = _start(Session(), offset_y_mm=-220)
    assert st["ey_mm_q10"] / 1024 == pytest.approx(-220, abs=1.5)
    assert st["ref_y_mm_q10"] / 1024 == pytest.approx(-220, abs=1.5)


def test_offset_is_in_the_robot_frame() -> None:
    s = Session()
    s.core.set_pose(0.0, 0.0, math.pi / 2)  # facing +y
    st = _start(s, offset_x_mm=100, offset_y_mm=0, offset_heading_mrad=round(500 * math.pi))
    # 100 mm ahead of a robot facing +y is (0, +100); heading +90 deg -> path faces -x (180 deg).
    assert st["ref_x_mm_q10"] / 1024 == pytest.approx(0, abs=1.5)
    assert st["ref_y_mm_q10"] / 1024 == pytest.approx(100, abs=1.5)
    th = (st["ref_theta_b32"] % 2**32) / 2**32 * 360
    assert th == pytest.approx(180, abs=0.5)


def test_bad_offset_heading_is_refused() -> None:
    s = Session()
    assert s.reply("ARM").name == "ACK"
    with pytest.raises(ValueError, match="offset_heading_mrad"):
        s.reply("START_TRAJECTORY", **CIRCLE, offset_x_mm=0, offset_y_mm=0,
                offset_heading_mrad=4000)  # fmt: skip


def test_cascade_closes_the_paper_offset() -> None:
    s = Session()
    # the test sends nothing for 20 s: the host timeout off, on purpose
    assert s.reply("PARAM_SET", id=param_id("host_timeout"), value=0).name == "ACK"
    plant = IdealPlant(s.core)
    _start(s, offset_y_mm=-220)
    states = [plant.tick() for _ in range(50 * 20)]
    assert all(st["state"] == 1 for st in states)  # armed throughout
    errs = [abs(st["ey_mm_q10"]) / 1024 for st in states]
    assert errs[0] > 200
    assert max(errs[-250:]) < 20  # closed to under 2 cm within 15 s

"""`TrajectorySpec`: the one SI -> START_TRAJECTORY conversion (run, calibrate, the page)."""

from __future__ import annotations

import math

import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive.session import TrajectoryError, TrajectorySpec
from fuzzydrive.ui.bridge import trajectory_fields

KIND = DEFAULT.enums["TrajectoryKind"]


def test_each_kind_sends_only_its_own_geometry() -> None:
    line = TrajectorySpec("line", 0.2, radius_m=0.5, length_m=2.0, laps=3).wire_fields()
    assert (line["kind"], line["radius_mm"], line["length_mm"], line["laps"]) == (
        int(KIND["LINE"]), 0, 2000, 0,
    )  # fmt: skip
    circle = TrajectorySpec("circle", 0.2, radius_m=0.5, length_m=2.0).wire_fields()
    assert (circle["radius_mm"], circle["length_mm"], circle["laps"]) == (500, 0, 1)
    square = TrajectorySpec("square", 0.3, radius_m=0.5, length_m=1.0, direction=-1).wire_fields()
    assert (square["kind"], square["radius_mm"], square["length_mm"]) == (
        int(KIND["SQUARE"]),
        0,
        1000,
    )
    assert (square["direction"], square["laps"], square["speed_mm_s"]) == (-1, 1, 300)
    assert TrajectorySpec("square", 0.2, length_m=1.0, laps=2).nominal_duration_s == 40.0


def test_a_square_needs_no_radius_and_a_circle_does() -> None:
    TrajectorySpec("square", 0.2, length_m=1.0).check()
    with pytest.raises(TrajectoryError, match="radius"):
        TrajectorySpec("circle", 0.2).check()


def test_the_page_sends_what_the_spec_sends() -> None:
    page = trajectory_fields(
        {"kind": "square", "speed": "0.25", "length": "0.8", "laps": "2", "direction": "cw",
         "offset_heading": "30"}
    )  # fmt: skip
    spec = TrajectorySpec("square", 0.25, length_m=0.8, laps=2, direction=-1,
                          offset_heading_rad=math.radians(30))  # fmt: skip
    assert page == spec.wire_fields()

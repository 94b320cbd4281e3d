"""Reference trajectories (firmware/core/trajectory.h) against their analytic formulas."""

from __future__ import annotations

import itertools
import math

from fuzzydrive.native.core import (
    TRAJ_CIRCLE,
    TRAJ_EIGHT,
    TRAJ_LINE,
    TRAJ_TWIST,
    Trajectory,
    b32_to_rad,
)

T = 0.02


def _xy(ref: dict[str, int]) -> tuple[float, float]:
    return ref["x_mm_q10"] / 1024, ref["y_mm_q10"] / 1024


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_circle_matches_formula() -> None:
    for direction in (1, -1):
        tr = Trajectory()
        origin = (0.3, -0.2, 0.7)
        assert tr.start(
            TRAJ_CIRCLE, speed_mm_s=200, radius_mm=500, direction=direction, origin=origin
        )
        x0, y0, th0 = origin[0] * 1000, origin[1] * 1000, origin[2]
        for k in range(2000):  # 40 s: 2.5 laps
            ref = tr.step()
            phi = 200 * k * T / 500
            lx, ly = 500 * math.sin(phi), direction * 500 * (1 - math.cos(phi))
            ex = x0 + lx * math.cos(th0) - ly * math.sin(th0)
            ey = y0 + lx * math.sin(th0) + ly * math.cos(th0)
            x, y = _xy(ref)
            assert abs(x - ex) < 0.1 and abs(y - ey) < 0.1, k
            assert abs(_wrap(b32_to_rad(ref["theta_b32"]) - (th0 + direction * phi))) < 1e-5
            assert ref["v_mm_s_q10"] == 200 * 1024
            assert abs(ref["omega_q15"] / 32768 - direction * 0.4) < 1e-4


def test_circle_laps_then_holds() -> None:
    tr = Trajectory()
    tr.start(TRAJ_CIRCLE, speed_mm_s=500, radius_mm=250, laps=1)
    period = 2 * math.pi * 250 / 500 / T  # ticks per lap
    refs = [tr.step() for _ in range(int(period) + 20)]
    assert refs[-1]["done"] == 1 and refs[-1]["v_mm_s_q10"] == 0
    x, y = _xy(refs[-1])
    assert abs(x) < 0.01 and abs(y) < 0.01  # holds at the start point


def test_line_with_length() -> None:
    tr = Trajectory()
    tr.start(TRAJ_LINE, speed_mm_s=333, length_mm=1000, origin=(0, 0, math.pi / 2))
    for k in range(100):
        x, y = _xy(tr.step())
        assert abs(x) < 0.01 and abs(y - 333 * k * T) < 0.01
    refs = [tr.step() for _ in range(200)]
    assert refs[-1]["done"] == 1 and refs[-1]["v_mm_s_q10"] == 0
    assert abs(_xy(refs[-1])[1] - 1000) < 0.01


def test_eight_alternates_direction() -> None:
    tr = Trajectory()
    tr.start(TRAJ_EIGHT, speed_mm_s=400, radius_mm=400)
    lap = int(2 * math.pi * 400 / 400 / T)
    refs = [tr.step() for _ in range(2 * lap + 2)]
    ys = [_xy(r)[1] for r in refs]
    assert max(ys[: lap // 2]) > 700  # first circle to the left (+y)
    assert min(ys[lap + 5 : lap + lap // 2]) < -700  # second to the right
    assert refs[lap // 4]["omega_q15"] > 0 > refs[lap + lap // 4]["omega_q15"]
    for r in (refs[lap], refs[lap + 1]):  # back at the start between the loops
        x, y = _xy(r)
        assert math.hypot(x, y) < 30


def test_twist_ramps_and_times_out() -> None:
    tr = Trajectory(timeout_ms=200, accel_mm_s2=1000, ang_accel_mrad_s2=10000)
    tr.start(TRAJ_TWIST, speed_mm_s=0)
    tr.twist(300, 1000)
    refs = [tr.step() for _ in range(5)]
    # ramp: 1000 mm/s^2 -> 20 mm/s per tick
    assert [r["v_mm_s_q10"] // 1024 for r in refs] == [20, 40, 60, 80, 100]
    assert all(r["has_pose"] == 0 for r in refs)
    refs = [tr.step() for _ in range(5)]  # 10 ticks = 200 ms: timeout fires
    assert refs[-1]["timed_out"] == 1
    later = [tr.step() for _ in range(50)]
    assert later[-1]["v_mm_s_q10"] == 0 and later[-1]["omega_q15"] == 0
    vs = [r["v_mm_s_q10"] for r in refs[-1:] + later]
    assert all(b <= a for a, b in itertools.pairwise(vs))  # monotone ramp down

"""Odometry (firmware/core/odometry.h) against analytic straight lines and arcs.

Constant integer count deltas per tick make the true motion an exact arc per tick, so the exact
(ICC) integration must reproduce the analytic pose to within rounding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzydrive.native.core import Odometry

D_UM, CPR, B_UM = 85000, 360, 250000


def _mm_per_count(corr_ppm: int = 0) -> float:
    return math.pi * D_UM / 1000 * (1 + corr_ppm / 1e6) / CPR


def _run(odo: Odometry, dl: int, dr: int, ticks: int) -> None:
    odo.update(0, 0)
    for k in range(1, ticks + 1):
        odo.update(k * dl, k * dr)


def _analytic(
    dl: int, dr: int, ticks: int, *, cl: int = 0, cr: int = 0, cb: int = 0
) -> tuple[float, float, float]:
    sl, sr = dl * _mm_per_count(cl), dr * _mm_per_count(cr)
    b = B_UM / 1000 * (1 + cb / 1e6)
    s, dth = (sl + sr) / 2 * ticks, (sr - sl) / b * ticks
    if abs(dth) < 1e-12:
        return s, 0.0, 0.0
    r = s / dth
    return r * math.sin(dth), r * (1 - math.cos(dth)), dth


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize(
    ("dl", "dr", "ticks"),
    [(10, 10, 300), (-7, -7, 200), (5, 8, 1000), (9, 3, 700), (-4, 4, 400), (13, 12, 2000)],
)
def test_arcs_and_lines(dl: int, dr: int, ticks: int) -> None:
    odo = Odometry()
    _run(odo, dl, dr, ticks)
    x, y, th = odo.pose()
    ex, ey, eth = _analytic(dl, dr, ticks)
    assert abs(x * 1000 - ex) < 0.3  # mm, after up to 2000 ticks and several turns
    assert abs(y * 1000 - ey) < 0.3
    assert abs(_wrap(th - eth)) < 1e-5


def test_correction_factors() -> None:
    cl, cr, cb = 3000, -2000, 10000
    odo = Odometry(corr_left_ppm=cl, corr_right_ppm=cr, corr_base_ppm=cb)
    _run(odo, 6, 9, 800)
    x, y, th = odo.pose()
    ex, ey, eth = _analytic(6, 9, 800, cl=cl, cr=cr, cb=cb)
    assert abs(x * 1000 - ex) < 0.3
    assert abs(y * 1000 - ey) < 0.3
    assert abs(_wrap(th - eth)) < 1e-5
    # and the nominal geometry differs visibly (the factors are applied)
    nominal = Odometry()
    _run(nominal, 6, 9, 800)
    assert abs(nominal.pose()[2] - th) > 0.01


def test_speeds_and_wraparound() -> None:
    odo = Odometry()
    start = 2**31 - 20  # counters wrapping past int32 max
    odo.update(start, start)
    odo.update(start + 10, start + 10)
    odo.update(start + 20, start + 20)
    odo.update(start + 30, start + 30)  # wraps
    r = odo.read()
    assert r["fault"] == 0
    v = r["v_l_q3"] / 8
    assert abs(v - 10 * _mm_per_count() * 50) < 0.15
    x, _, _ = odo.pose()
    assert abs(x * 1000 - 30 * _mm_per_count()) < 0.01


def test_encoder_jump_is_a_fault() -> None:
    odo = Odometry()
    odo.update(0, 0)
    odo.update(500, 0)
    assert odo.read()["fault"] == 1


def test_bad_geometry_refused() -> None:
    with pytest.raises(ValueError):
        Odometry(wheel_diam_um=0)


def test_sinc_fast_path_threshold() -> None:
    # odometry_update skips the sinc series when |h| <= 181, h = clamp(rad(half), +-32768) with
    # rad(b) = ((b >> 12) 3217 + 2^13) >> 14 (trig_b32_to_rad_q15), and tests that on half itself:
    # half >= 925 2^12 or half < -924 2^12. Equal for every half (rad depends on half >> 12 only).
    s = np.arange(-(1 << 19), 1 << 19, dtype=np.int64)
    h = np.clip((s * 3217 + (1 << 13)) >> 14, -32768, 32768)
    half = s << 12
    slow = (half >= 925 * 4096) | (half < -924 * 4096)
    assert np.array_equal(np.abs(h) > 181, slow)
    assert np.array_equal(
        np.abs(h) > 181, ((half + 4095) >= 925 * 4096) | ((half + 4095) < -924 * 4096)
    )


def test_rate_outside_one_to_255_is_refused() -> None:
    # The tick's speed products take the rate as 16 bits times 8 (odometry_config refuses more).
    for bad in (0, 256, 1000):
        with pytest.raises(ValueError, match=f"rate_hz={bad} outside 1..255"):
            Odometry(rate_hz=bad)
    odo = Odometry(rate_hz=255)
    odo.update(0, 0)
    odo.update(10, 10)
    r = odo.read()
    # 10 counts of an 85 mm wheel at 360 counts/rev in 1/255 s
    want = 10 * math.pi * 85.0 / 360 * 255
    assert abs(r["v_l_q3"] / 8 - want) < 0.01 * want, r

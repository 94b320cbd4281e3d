"""Robot-frame tracking errors and the composite E (firmware/core/tracking.h)."""

from __future__ import annotations

import math
import random

from fuzzydrive.native.core import rad_to_b32, tracking_errors


def test_errors_match_formulas() -> None:
    rng = random.Random(5)
    for _ in range(3000):
        x, y, th = rng.uniform(-3000, 3000), rng.uniform(-3000, 3000), rng.uniform(-4, 4)
        xr, yr, thr = x + rng.uniform(-800, 800), y + rng.uniform(-800, 800), rng.uniform(-4, 4)
        alpha = rng.randint(0, 500)
        e = tracking_errors(
            (round(x * 1024), round(y * 1024), rad_to_b32(th)),
            (round(xr * 1024), round(yr * 1024), rad_to_b32(thr)),
            alpha,
        )
        dx, dy = xr - x, yr - y
        ex = math.cos(th) * dx + math.sin(th) * dy
        ey = -math.sin(th) * dx + math.cos(th) * dy
        eth = (thr - th + math.pi) % (2 * math.pi) - math.pi
        # mm Q4, a 16-bit heading (2^-16 turn) and its sine: within 0.2 mm at 1.1 m
        assert abs(e["ex_mm_q4"] / 16 - ex) < 0.2
        assert abs(e["ey_mm_q4"] / 16 - ey) < 0.2
        assert abs(e["eth_b16"] / 65536 * 2 * math.pi - eth) < 5e-5
        comp = math.hypot(ex, ey) + alpha * abs(eth)
        assert abs(e["e_comp_mm_q4"] / 16 - comp) < 0.3 + 1e-4 * comp


def test_sign_convention_path_to_the_left() -> None:
    # robot at the origin heading +x, reference 100 mm to its left: e_y > 0
    e = tracking_errors((0, 0, 0), (0, 100 * 1024, 0), 0)
    assert e["ey_mm_q4"] == 100 * 16 and e["ex_mm_q4"] == 0


def test_errors_beyond_two_metres_saturate_in_their_direction() -> None:
    # 3 m ahead and 1.5 m left of a robot heading +y: e_x saturates, e_y keeps its share
    e = tracking_errors((0, 0, rad_to_b32(math.pi / 2)), (-1500 * 1024, 3000 * 1024, 0), 0)
    assert e["ex_mm_q4"] == 32767
    assert abs(e["ey_mm_q4"] / 16 - 1500) < 1
    # far away in any direction: both saturate with the right signs, nothing wraps
    for dx, dy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
        far = tracking_errors((0, 0, 0), (dx * 900_000 * 1024, dy * 900_000 * 1024, 0), 0)
        assert (far["ex_mm_q4"], far["ey_mm_q4"]) == (dx * 32767, dy * 32767)

"""Robot-frame tracking errors and the composite E (firmware/core/tracking.h)."""

from __future__ import annotations

import math
import random

from fuzzydrive.native.core import b32_to_rad, rad_to_b32, tracking_errors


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
        assert abs(e["ex_mm_q10"] / 1024 - ex) < 0.1
        assert abs(e["ey_mm_q10"] / 1024 - ey) < 0.1
        assert abs(b32_to_rad(e["eth_b32"]) - eth) < 1e-6
        comp = math.hypot(ex, ey) + alpha * abs(eth)
        assert abs(e["e_comp_mm_q10"] / 1024 - comp) < 0.2 + 1e-4 * comp


def test_sign_convention_path_to_the_left() -> None:
    # robot at the origin heading +x, reference 100 mm to its left: e_y > 0
    e = tracking_errors((0, 0, 0), (0, 100 * 1024, 0), 0)
    # the per-tick cosine is saturated at 1 - 2^-15 (int16): 100 mm reads 3 LSB (3 um) short
    assert abs(e["ey_mm_q10"] - 100 * 1024) <= 4 and e["ex_mm_q10"] == 0

"""Integer trigonometry: documented accuracy of sin/cos/atan2/sqrt/hypot (firmware/core/trig.h)."""

from __future__ import annotations

import ctypes
import math
import random

import numpy as np

TURN = 1 << 32


def test_sin_cos_within_two_lsb(lib: ctypes.CDLL) -> None:
    rng = random.Random(1)
    angles = [i << 20 for i in range(4096)] + [rng.randrange(TURN) for _ in range(20000)]
    angles += [0, 1 << 30, 1 << 31, 3 << 30, TURN - 1]
    worst = 0.0
    for a in angles:
        rad = a * 2 * math.pi / TURN
        worst = max(worst, abs(lib.fd_trig_sin_q15(a) - 32768 * math.sin(rad)))
        worst = max(worst, abs(lib.fd_trig_cos_q15(a) - 32768 * math.cos(rad)))
    assert worst <= 2.0


def test_sin_exact_at_quadrants(lib: ctypes.CDLL) -> None:
    assert [lib.fd_trig_sin_q15(q << 30) for q in range(4)] == [0, 32768, 0, -32768]
    assert [lib.fd_trig_cos_q15(q << 30) for q in range(4)] == [32768, 0, -32768, 0]


def test_atan2_accuracy(lib: ctypes.CDLL) -> None:
    rng = random.Random(2)
    for _ in range(5000):
        r = 10 ** rng.uniform(2.5, 9.2)
        phi = rng.uniform(-math.pi, math.pi)
        x, y = round(r * math.cos(phi)), round(r * math.sin(phi))
        got = lib.fd_trig_atan2_b32(y, x)
        err = (got - math.atan2(y, x) * TURN / (2 * math.pi)) % TURN
        err = min(err, TURN - err) * 2 * math.pi / TURN
        assert err < 2e-6, (x, y)
    assert lib.fd_trig_atan2_b32(0, 0) == 0
    assert lib.fd_trig_atan2_b32(0, -1) == 1 << 31
    assert lib.fd_trig_atan2_b32(0, 5) == 0
    # -135 deg at the extremes: no overflow (within 2e-6 rad = 1367 units)
    assert abs(lib.fd_trig_atan2_b32(-(2**31), -(2**31)) - (5 << 29)) < 1367


def test_sqrt_exact(lib: ctypes.CDLL) -> None:
    rng = np.random.default_rng(3)
    values = [0, 1, 2, 3, 4, 2**32 - 1, 2**31, 65535**2, 65535**2 - 1]
    values += [int(v) for v in rng.integers(0, 2**32, 20000, dtype=np.uint64)]
    for v in values:
        assert lib.fd_trig_sqrt_u32(v) == math.isqrt(v), v


def test_hypot(lib: ctypes.CDLL) -> None:
    rng = random.Random(4)
    for _ in range(5000):
        a, b = rng.randint(-(2**31), 2**31 - 1), rng.randint(-(2**31), 2**31 - 1)
        exact = math.hypot(a, b)
        assert abs(lib.fd_trig_hypot(a, b) - exact) <= exact * 2**-13 + 1
    assert lib.fd_trig_hypot(3000, -4000) == 5000

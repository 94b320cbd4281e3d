"""The outer loop's AVR-only arithmetic (simavr) equals the host build's C / the exact values.

trig_sincos_q15 has an AVR-only assembly form (firmware/core/trig.cpp) that the AVR's
trig_sin_q15 / trig_cos_q15 also use; the host build keeps the portable table interpolation.
Both must give the same value for every angle, so host and AVR stay bit-identical: every table
segment (its ends and its middle, in all four quadrants, with the low bytes that the mirror
borrows from) and random angles are compared. fx_mul32x8, fx_mul32x8u and fx_mulu16 (fixed.h,
inline assembly on the AVR) must give the low 32 bits of the product / the exact product;
trig_b32_to_rad_q15, trig_b32_to_mrad and trig_rad_q15_to_mrad (telemetry) must equal the
host's value.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from fuzzydrive import native

from .avrprog import AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

BATCH = 48


@pytest.fixture(scope="module")
def outer_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    return build(tmp_path_factory, "outer_selftest.cpp", ["trig.cpp", "fixed.cpp"])


def _angles() -> list[int]:
    rng = random.Random(7)
    angles = []
    for q in range(4):
        for i in range(129):  # segment ends (2^23 apart), their neighbours and middles
            base = (q << 30) + (i << 23)
            for d in (-257, -256, -255, -1, 0, 1, 255, 256, 257, 1 << 22):
                angles.append((base + d) % (1 << 32))
    angles += [0, 1, 0xFFFFFFFF, 0x3FFFFFFF, 0x40000000, 0x7FFFFFFF, 0x80000000, 0xC0000000]
    angles += [rng.randrange(1 << 32) for _ in range(6000)]
    return angles


def _wrap32(r: int) -> int:
    r &= 0xFFFFFFFF
    return r - (1 << 32) if r & 0x80000000 else r


def _mul_cases(lo: int, hi: int, seed: int) -> list[tuple[int, int]]:
    rng = random.Random(seed)
    edges_a = [0, 1, 2, 255, 256, 0x7FFF, 0x8000, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000,
               0xFFFFFFFF, 0x12345678, 0xEDCBA988, 0x00FFFFFF, 0xFF000001]  # fmt: skip
    edges_b = [lo, hi, 0, 1, -1, 2, -2, 63, 64, -64, 127, -127, 255, 256, 0x7FFF, 0x8000, 0xFFFF]
    cases = [(a, b) for a in edges_a for b in edges_b if lo <= b <= hi]
    cases += [(rng.randrange(1 << 32), rng.randint(lo, hi)) for _ in range(3000)]
    return cases


def _ops() -> dict[str, tuple[int, list[tuple[int, int]], object]]:
    angles = [(a, 0) for a in _angles()]
    rad = angles[::3] + [(e & 0xFFFFFFFF, 0) for e in (-1, -4096, -4097, 4095, 2**31 - 1, -(2**31))]

    def sat(v: int) -> int:
        return max(-32767, min(32767, v))

    def sincos(a: int, b: int) -> tuple[int, int]:
        lib = native.load()  # the host build's portable C
        return lib.fd_trig_sin_q15(a), lib.fd_trig_cos_q15(a)

    def sincos_sat(a: int, b: int) -> tuple[int, int]:
        # trig_sincos_q15: the exact values saturated at +-32767 (int16, for 16 x 16 products)
        s, c = sincos(a, b)
        return sat(s), sat(c)

    def mul32x8(a: int, b: int) -> tuple[int, int]:
        return _wrap32(a * b), 0

    def mulu16(a: int, b: int) -> tuple[int, int]:
        return _wrap32((a & 0xFFFF) * (b & 0xFFFF)), 0

    def to_rad(a: int, b: int) -> tuple[int, int]:
        # the definition: round((b32 >> 12) * 6434 / 2^15) half up (fx_mul_q15), b32 signed
        return ((_wrap32(a) >> 12) * 6434 + (1 << 14)) >> 15, 0

    def to_mrad(a: int, b: int) -> tuple[int, int]:
        # the definition: (int16_t)((trig_b32_to_rad_q15(b) * 1000 + 16384) >> 15)
        v = ((to_rad(a, b)[0] * 1000 + (1 << 14)) >> 15) & 0xFFFF
        return v - ((v & 0x8000) << 1), 0

    # every t = b >> 16 near 0, +-pi/2, +-pi and the ends with each u (bits 12..15) and the low
    # bits, every product byte boundary of t, and random angles
    rng_m = random.Random(17)
    ts = {t + d for t in (0, 1 << 14, 1 << 15, -(1 << 14), -(1 << 15), (1 << 15) - 1)
          for d in range(-40, 41)} | {k << s for k in (1, -1) for s in range(16)}  # fmt: skip
    ts = {t for t in ts if -(1 << 15) <= t < (1 << 15)} | {rng_m.randrange(1 << 16) - (1 << 15)
                                                           for _ in range(300)}  # fmt: skip
    mrad = [(((t << 16) | (u << 12) | low) & 0xFFFFFFFF, 0) for t in sorted(ts)
            for u in range(16) for low in (0, 0xFFF)]  # fmt: skip
    mrad += [(rng_m.randrange(1 << 32), 0) for _ in range(4000)]

    def rad_to_mrad(a: int, b: int) -> tuple[int, int]:
        # the definition: (int16_t)((r * 1000 + 16384) >> 15) for |r| < 2^23
        v = ((_wrap32(a) * 1000 + (1 << 14)) >> 15) & 0xFFFF
        return v - ((v & 0x8000) << 1), 0

    # every r near 0, +-pi/2, +-pi (102944) and the ends of the 24-bit range, and random ones
    rs = {r + d for r in (0, 51472, 102944, -51472, -102944, (1 << 23) - 1, -(1 << 23))
          for d in range(-600, 601)}  # fmt: skip
    rs |= {rng_m.randrange(-(1 << 23), 1 << 23) for _ in range(3000)}
    rad_m = [(r & 0xFFFFFFFF, 0) for r in sorted(rs) if -(1 << 23) <= r < (1 << 23)]

    rng = random.Random(13)
    roots = [0, 1, 2, 255, 256, 257, 4095, 4096, 65535] + [
        rng.randrange(1 << 16) for _ in range(400)
    ]
    sq = [r * r + d for r in roots for d in (-1, 0, 1) if 0 <= r * r + d < (1 << 32)]
    sq += [(1 << 32) - 1, (1 << 16) - 1, 1 << 16, (1 << 16) + 1]
    sq += [rng.randrange(1 << 32) for _ in range(1500)] + [
        rng.randrange(1 << 16) for _ in range(500)
    ]

    def isqrt(a: int, b: int) -> tuple[int, int]:
        return math.isqrt(a), 0

    def q13(a: int, b: int) -> tuple[int, int]:
        sa = (a & 0xFFFF) - ((a & 0x8000) << 1)
        sb = (b & 0xFFFF) - ((b & 0x8000) << 1)
        return (sa * sb + (1 << 12)) >> 13, 0

    return {
        "fx_mul16_q13": (7, _mul_cases(-32768, 32767, 14), q13),
        "trig_sqrt_u32": (6, [(v, 0) for v in sq], isqrt),
        "trig_sincos_q15": (1, angles, sincos_sat),
        "trig_sin_cos_q15": (2, angles, sincos),
        "fx_mul32x8": (3, _mul_cases(-128, 127, 11), mul32x8),
        "fx_mul32x8u": (10, _mul_cases(0, 255, 15), mul32x8),
        "fx_mulu16": (4, _mul_cases(0, 0xFFFF, 12), mulu16),
        "trig_b32_to_rad_q15": (5, rad, to_rad),
        "trig_b32_to_mrad": (8, mrad, to_mrad),
        "trig_rad_q15_to_mrad": (9, rad_m, rad_to_mrad),
    }


OPS = _ops()


@pytest.mark.parametrize("name", sorted(OPS))
def test_outer_math_on_the_avr_is_exact(outer_elf: Path, harness_lib: Path, name: str) -> None:
    op, cases, want_of = OPS[name]

    def write(j: int, case: tuple[int, int]) -> None:
        prog.put("fd_t_a", case[0], offset=4 * j)
        prog.put("fd_t_b", case[1], offset=4 * j)

    def read(j: int, case: tuple[int, int]) -> tuple[int, int]:
        return prog.get("fd_t_s", offset=4 * j), prog.get("fd_t_c", offset=4 * j)

    with AvrProgram(outer_elf, harness_lib) as prog:
        got = prog.map(op, cases, BATCH, write, read)
    wants = [want_of(a, b) for a, b in cases]  # type: ignore[operator]
    bad = [(c, g, w) for c, g, w in zip(cases, got, wants, strict=True) if g != w]
    assert not bad, bad[:10]

"""The core's fixed-point primitives as compiled for the AVR (simavr) equal the exact arithmetic.

fx_mul_q15 (firmware/core/fixed.cpp) is plain C on both targets.
Both must give round-half-up(a q / 2^15) (floor of (a q + 2^14) / 2^15) for the documented
range |a| < 2^30, q an int16, so host and AVR stay bit-identical. fx_mul32x16 / fx_mul32x16u
(firmware/core/fixed.h) call libgcc's 16x32 routines on the AVR and must give the low 32 bits
of the product, as the plain 32x32 multiply they replace. fx_umuldiv and fx_muldiv are assembly
on the AVR (C on the host): the exact rounded quotient and overflow flag, and few enough cycles
a call.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from .avrprog import AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

BATCH = 48


@pytest.fixture(scope="module")
def fixed_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    return build(tmp_path_factory, "fixed_selftest.cpp", ["fixed.cpp"])


def _wrap32(r: int) -> int:
    r &= 0xFFFFFFFF
    return r - (1 << 32) if r & 0x80000000 else r


def _exact(a: int, q: int) -> int:
    return _wrap32((a * q + (1 << 14)) >> 15)  # Python >> is floor


def _mul_cases(unsigned: bool) -> list[tuple[int, int]]:
    rng = random.Random(5 + unsigned)
    lo, hi = (0, 65535) if unsigned else (-32768, 32767)
    edges_a = [0, 1, -1, 255, -256, 32767, -32768, 65535, -65536, 2**31 - 1, -(2**31),
               0x12345678, -0x12345678]  # fmt: skip
    edges_b = [lo, hi, 0, 1, 2, 255, 256, 1000, 32767] + ([] if unsigned else [-1, -2, -1000])
    cases = [(a, b) for a in edges_a for b in edges_b]
    for _ in range(2000):
        cases.append((rng.randint(-(2**31), 2**31 - 1), rng.randint(lo, hi)))
    return cases


def _cases() -> list[tuple[int, int]]:
    rng = random.Random(4)
    edges_a = [0, 1, -1, 2, -2, 32767, -32768, 65535, 65536, -65536, (1 << 30) - 1, -(1 << 30) + 1,
               0x12345678 >> 2, -(0x12345678 >> 2), 1 << 29, -(1 << 29)]  # fmt: skip
    edges_q = [0, 1, -1, 2, -2, 6434, 16384, -16384, 32767, -32767, -32768]  # a Q15 int16
    cases = [(a, q) for a in edges_a for q in edges_q]
    for _ in range(3000):
        a = rng.randint(-(1 << 30) + 1, (1 << 30) - 1)
        if rng.random() < 0.3:
            a >>= rng.randint(0, 29)
        q = rng.randint(-32768, 32767)
        cases.append((a, q))
    return cases


def _u32(v: int) -> int:
    return v & 0xFFFFFFFF


def _umuldiv(n1: int, n2: int, d1: int, d2: int) -> tuple[int, int]:
    """(low 32 bits of the quotient, overflow flag) as fixed.h documents fx_umuldiv."""
    n1, n2, d1, d2 = (_u32(v) for v in (n1, n2, d1, d2))
    d = d1 * d2
    if d == 0:
        return -1, 1  # all ones
    q = ((n1 * n2 + d // 2) & (2**64 - 1)) // d  # the 64-bit sum wraps, as documented
    return _wrap32(q), int(q > 0x7FFFFFFF)


def _muldiv(a: int, b: int, c: int) -> int:
    q, _ = _umuldiv(abs(a), abs(b), abs(c), 1)
    neg = ((a < 0) != (b < 0)) != (c < 0)
    return _wrap32(-q if neg else q)


def _div_cases(signed: bool) -> list[tuple[int, ...]]:
    rng = random.Random(6 + signed)
    big = [0, 1, 2, 3, 255, 1000, 65535, 65536, 10**6, 2**31 - 1, 2**31, 2**32 - 1]
    cases: list[tuple[int, ...]] = []
    if signed:
        vals = [0, 1, -1, 7, -7, 1000, -1000, 255000, 8388608, 2**31 - 1, -(2**31) + 1, -(2**31)]
        cases += [(a, b, c) for a in vals for b in vals for c in vals if c != 0]
        for _ in range(1500):
            cases.append(tuple(rng.randint(-(2**31) + 1, 2**31 - 1) >> rng.randint(0, 30)
                               for _ in range(3)))  # fmt: skip
        return [cs for cs in cases if cs[2] != 0]
    cases += [
        (a, b, c, d) for a in big[::2] for b in big[1::2] for c in big[::3] for d in big[1::3]
    ]
    # divisors of 2^63 and more (the remainder's shift carries out on the AVR), sums that wrap
    m = 2**32 - 1
    cases += [(a, b, c, d) for a in (m, m - 1, 2**31) for b in (m, 3) for c in (m, 2**31 + 1)
              for d in (m, m - 2, 2**31)]  # fmt: skip
    for _ in range(2500):
        cases.append(tuple(rng.randint(0, 2**32 - 1) >> rng.randint(0, 31) for _ in range(4)))
    return cases


OPS = {
    "fx_mul_q15": (1, _cases, _exact),
    "fx_muldiv": (4, lambda: _div_cases(True), _muldiv),
    "fx_umuldiv": (5, lambda: _div_cases(False), _umuldiv),
    "fx_mul32x16": (2, lambda: _mul_cases(False), lambda a, b: _wrap32(a * b)),
    "fx_mul32x16u": (3, lambda: _mul_cases(True), lambda a, b: _wrap32(a * b)),
}


@pytest.mark.parametrize("name", sorted(OPS))
def test_fixed_point_on_the_avr_is_exact(fixed_elf: Path, harness_lib: Path, name: str) -> None:
    op, make_cases, exact = OPS[name]
    cases = make_cases()

    def write(j: int, args: tuple[int, ...]) -> None:
        for arr, v in zip(("fd_t_a", "fd_t_q", "fd_t_c", "fd_t_d"), args, strict=False):
            prog.put(arr, v, offset=4 * j)

    def read(j: int, args: tuple[int, ...]) -> object:
        r = prog.get("fd_t_r", offset=4 * j)
        return (r, prog.get("fd_t_o", size=1, offset=j, signed=False)) if op == 5 else r

    with AvrProgram(fixed_elf, harness_lib) as prog:
        got = prog.map(op, cases, BATCH, write, read)
    bad = [(args, g, exact(*args)) for args, g in zip(cases, got, strict=True) if g != exact(*args)]
    assert not bad, bad[:10]

"""send_telemetry's and app_step's AVR-only conversions (simavr) equal their plain forms.

q10_to_milli and ki_t_to_milli (firmware/core/app.cpp, plain C on both targets;
tests/core/test_telemetry_conv.py checks the host build) must be (k 1000 + 512) >> 10 for a Q10
gain and (k 50000 + 32768) >> 16 for K_i T in Q16 at 50 Hz: every byte boundary of k, both ends
and random values. duty_q15_to_255 (the motor
command in duty/255) must be (d * 255 + 16384) >> 15 for every int16 d. q10_to_mm16 must be
sat16((v + 512) >> 10), v + 512 modulo 2^32: both ends of the saturation, every byte boundary and
random values.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

import pytest

from .avrprog import CORE, AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

BATCH = 48


@pytest.fixture(scope="module")
def telemetry_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    sources = sorted(p.name for p in CORE.glob("*.cpp") if p.name != "app.cpp")
    return build(tmp_path_factory, "telemetry_selftest.cpp", sources)


def _wrap32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v


def _gain_cases() -> list[int]:
    rng = random.Random(21)
    ks = {b * m + d for b in (1, 1 << 8) for m in range(0, 256, 17) for d in (-1, 0, 1)}
    ks |= {0, 1, 1023, 1024, 32767, 32768, 65534, 65535}
    ks |= {rng.randrange(1 << 16) for _ in range(3000)}
    return sorted(k for k in ks if 0 <= k < 65536)


@pytest.mark.parametrize(
    ("op", "plain"),
    [(1, lambda k: (k * 1000 + 512) >> 10), (4, lambda k: (k * 50000 + 32768) >> 16)],
    ids=["q10_to_milli", "ki_t_to_milli"],
)
def test_gain_conversions_on_the_avr_are_the_plain_forms(
    telemetry_elf: Path, harness_lib: Path, op: int, plain: Callable[[int], int]
) -> None:
    cases = _gain_cases()

    def write(j: int, k: int) -> None:
        prog.put("fd_t_a", k, offset=4 * j)

    def read(j: int, k: int) -> int:
        return prog.get("fd_t_s", offset=4 * j, signed=False)

    with AvrProgram(telemetry_elf, harness_lib) as prog:
        got = prog.map(op, cases, BATCH, write, read)
    bad = [(k, g, plain(k)) for k, g in zip(cases, got, strict=True) if g != plain(k)]
    assert not bad, bad[:10]


def test_duty_q15_to_255_on_the_avr_is_the_plain_form(
    telemetry_elf: Path, harness_lib: Path
) -> None:
    cases = list(range(-32768, 32768))

    def write(j: int, d: int) -> None:
        prog.put("fd_t_a", d, offset=4 * j)

    def read(j: int, d: int) -> int:
        return prog.get("fd_t_s", offset=4 * j)

    with AvrProgram(telemetry_elf, harness_lib) as prog:
        got = prog.map(2, cases, BATCH, write, read)
    bad = [(d, g) for d, g in zip(cases, got, strict=True) if g != (d * 255 + 16384) >> 15]
    assert not bad, bad[:10]


def _q10_to_mm16(v: int) -> int:
    return min(max(_wrap32(v + 512) >> 10, -32768), 32767)


def test_q10_to_mm16_on_the_avr_is_the_plain_form(telemetry_elf: Path, harness_lib: Path) -> None:
    rng = random.Random(22)
    vs = {
        b * m + d for b in (1, 1 << 8, 1 << 16, 1 << 24) for m in range(-3, 4) for d in (-1, 0, 1)
    }
    for e in (-(1 << 25), 1 << 25, 0):  # the saturation ends and 0, +- a few LSB of the rounding
        vs |= {e - 512 + d for d in range(-1100, 1100)}
    vs |= {0x7FFFFFFF, -0x80000000, 0x7FFFFFFF - 511, 0x7FFFFFFF - 512}
    vs |= {rng.randrange(1 << 32) - (1 << 31) for _ in range(3000)}
    vs |= {rng.randrange(1 << 27) - (1 << 26) for _ in range(3000)}
    cases = sorted(vs)

    def write(j: int, v: int) -> None:
        prog.put("fd_t_a", v, offset=4 * j)

    def read(j: int, v: int) -> int:
        return prog.get("fd_t_s", offset=4 * j)

    with AvrProgram(telemetry_elf, harness_lib) as prog:
        got = prog.map(3, cases, BATCH, write, read)
    bad = [(v, g, _q10_to_mm16(v)) for v, g in zip(cases, got, strict=True) if g != _q10_to_mm16(v)]
    assert not bad, bad[:10]

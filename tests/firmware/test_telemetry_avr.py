"""send_telemetry's and app_step's AVR-only conversions (simavr) equal their plain forms.

q8_to_milli (firmware/core/app.cpp, plain C on both targets; tests/core/test_telemetry_conv.py
checks the host build) must be min((clamp(k, 0, 65535) * 1000 + 128) >> 8, 65535) for a Q8 gain:
every byte boundary of k, the ends of the clamps and random values. duty_q15_to_255 (the motor
command in duty/255) must be (d * 255 + 16384) >> 15 for every int16 d. q10_to_mm16 must be
sat16((v + 512) >> 10), v + 512 modulo 2^32: both ends of the saturation, every byte boundary and
random values.
"""

from __future__ import annotations

import random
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


def _q8_to_milli(k: int) -> int:
    # q8_to_milli: the Q8 gain clamped to [0, 65535], (k 1000 + 128) >> 8, saturated at 65535
    return min((max(0, min(k, 65535)) * 1000 + 128) >> 8, 65535)


def _q12_cases() -> list[int]:
    rng = random.Random(21)
    ks = {
        b * m + d for b in (1, 1 << 8, 1 << 16, 1 << 24) for m in range(-3, 4) for d in (-1, 0, 1)
    }
    ks |= {0x7FFFFFFF, -0x80000000, 32767, 65534, 131068, -131072}
    for j in range(-600, 601, 3):  # x = k 1000 + 2048 near j 2^32 + {0, 2^28, 2^31}
        for e in (0, 1 << 28, 1 << 31):
            k0 = (j * (1 << 32) + e - 2048) // 1000
            ks |= {k for k in range(k0 - 3, k0 + 4) if -(2**31) <= k < 2**31}
    ks |= {rng.randrange(1 << 32) - (1 << 31) for _ in range(3000)}
    ks |= {rng.randrange(1 << 20) - (1 << 19) for _ in range(2000)}  # the gains' own range
    return sorted(ks)


def test_q8_to_milli_on_the_avr_is_the_plain_form(telemetry_elf: Path, harness_lib: Path) -> None:
    cases = _q12_cases()

    def write(j: int, k: int) -> None:
        prog.put("fd_t_a", k, offset=4 * j)

    def read(j: int, k: int) -> int:
        return prog.get("fd_t_s", offset=4 * j, signed=False)

    with AvrProgram(telemetry_elf, harness_lib) as prog:
        got = prog.map(1, cases, BATCH, write, read)
    bad = [(k, g, _q8_to_milli(k)) for k, g in zip(cases, got, strict=True) if g != _q8_to_milli(k)]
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

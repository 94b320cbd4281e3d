"""The controller's AVR-only helpers (simavr) equal the exact arithmetic.

norm_q15 (firmware/core/controller.cpp) is a register-only assembly leaf on the AVR; the host
build keeps the C form. Both must be fx_norm_q15(x, max, k) for k = floor(2^30 / max), the pair
controller_configure stores: sat(x / max) in Q15, round half up, in [-32768, 32768]. Here the
AVR form meets that definition for maxima on both sides of 2^15 (the two product forms), the
parameter range's ends (1 mm .. 100 m in Q10) and random ones, with x at the clamp edges, the
int32 ends and random values.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from .avrprog import AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

BATCH = 48


@pytest.fixture(scope="module")
def controller_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    sources = ["fixed.cpp", "trig.cpp", "gain_scheduler.cpp", "pid.cpp", "wheel_control.cpp",
               "motor_flc.cpp", "tracking.cpp"]  # fmt: skip
    return build(tmp_path_factory, "controller_selftest.cpp", sources)


def _norm_q15(x: int, mx: int) -> int:
    k = (1 << 30) // mx
    c = min(max(x, -mx), mx)
    return min(max((c * k + (1 << 14)) >> 15, -32768), 32768)


def _cases() -> list[tuple[int, int]]:
    rng = random.Random(23)
    maxes = [1, 2, 3, 7, 255, 256, 1024, 32767, 32768, 32769, 65535, 65536, 65537, 102400,
             204800, 512000, 100000 * 1024, (1 << 30) - 1]  # fmt: skip
    maxes += [rng.randrange(1, 1 << 15) for _ in range(12)]
    maxes += [rng.randrange(1 << 15, 1 << 30) for _ in range(12)]
    cases = []
    for mx in maxes:
        xs = {0, 1, -1, mx, -mx, mx + 1, -mx - 1, mx - 1, -mx + 1, 2**31 - 1, -(2**31)}
        xs |= {rng.randrange(-2 * mx - 2, 2 * mx + 3) for _ in range(60)}
        xs |= {rng.randrange(1 << 32) - (1 << 31) for _ in range(10)}
        cases += [(x, mx) for x in sorted(xs) if -(2**31) <= x < 2**31]
    return cases


def test_norm_q15_on_the_avr_is_the_definition(controller_elf: Path, harness_lib: Path) -> None:
    cases = _cases()

    def write(j: int, case: tuple[int, int]) -> None:
        prog.put("fd_t_a", case[0], offset=4 * j)
        prog.put("fd_t_b", case[1], offset=4 * j)

    def read(j: int, case: tuple[int, int]) -> int:
        return prog.get("fd_t_s", offset=4 * j)

    with AvrProgram(controller_elf, harness_lib) as prog:
        got = prog.map(1, cases, BATCH, write, read)
    bad = [(c, g, _norm_q15(*c)) for c, g in zip(cases, got, strict=True) if g != _norm_q15(*c)]
    assert not bad, bad[:10]

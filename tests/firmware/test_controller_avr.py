"""The controller's normalisation built for the AVR (simavr) equals the exact arithmetic.

normalise (firmware/core/controller.cpp) is fx_norm_q15(x, max, k) for k = floor(2^30 / max),
the pair controller_configure stores, saturated to int16: sat(x / max) in Q15, round half up,
in [-32768, 32767], for a 16-bit x (mm Q4 or mm/s Q3). Here the AVR build meets that definition
for maxima on both sides of 2^15 (the two product forms), the parameter ranges' ends and random
ones, with x at the clamp edges, the int16 ends and random values.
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
    return min(max((c * k + (1 << 14)) >> 15, -32768), 32767)


def _cases() -> list[tuple[int, int]]:
    rng = random.Random(23)
    maxes = [1, 2, 3, 7, 8, 16, 255, 256, 1024, 32767, 32768, 32769, 40000, 65535, 65536, 80000,
             102400, (1 << 30) - 1]  # fmt: skip
    maxes += [rng.randrange(1, 1 << 15) for _ in range(12)]
    maxes += [rng.randrange(1 << 15, 1 << 30) for _ in range(12)]
    cases = []
    for mx in maxes:
        xs = {0, 1, -1, mx, -mx, mx + 1, -mx - 1, mx - 1, -mx + 1, 32767, -32768}
        xs |= {rng.randrange(-2 * mx - 2, 2 * mx + 3) for _ in range(60)}
        xs |= {rng.randrange(1 << 16) - (1 << 15) for _ in range(10)}
        cases += [(x, mx) for x in sorted(xs) if -(2**15) <= x < 2**15]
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

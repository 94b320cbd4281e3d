"""The core's fixed-point primitives as compiled for the AVR (simavr) equal the exact arithmetic.

fx_mul_q15 has an AVR-only assembly fast path (firmware/core/fixed.cpp); the host build uses C.
Both must give round-half-up(a q / 2^15) (floor of (a q + 2^14) / 2^15) for the documented
range |a| < 2^30, |q| <= 2^16, so host and AVR stay bit-identical. fx_mul32x16 / fx_mul32x16u
(firmware/core/fixed.h) call libgcc's 16x32 routines on the AVR and must give the low 32 bits
of the product, as the plain 32x32 multiply they replace.
"""

from __future__ import annotations

import random
import shutil
import subprocess
from pathlib import Path

import pytest

from fuzzydrive_sim.simavr import SimAVR

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
BATCH = 48


@pytest.fixture(scope="module")
def fixed_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    if shutil.which("avr-g++") is None:
        pytest.skip("avr-g++ not installed")
    out = tmp_path_factory.mktemp("fixed") / "fixed.elf"
    cmd = [
        "avr-g++", "-mmcu=atmega328p", "-DF_CPU=16000000L", "-Os", "-std=gnu++14",
        "-fno-exceptions", "-Wall", "-Wextra", "-Werror", "-mcall-prologues",
        f"-I{ROOT / 'firmware/core'}", f"-I{ROOT / 'firmware/hal/avr'}",
        str(HERE / "fixed_selftest.cpp"), str(ROOT / "firmware/core/fixed.cpp"), "-o", str(out),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def _symbols(elf: Path) -> dict[str, int]:
    nm = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    syms = {}
    for line in nm.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2].startswith("fd_t_"):
            syms[parts[2]] = int(parts[0], 16) & 0xFFFF  # data space: drop the 0x800000 tag
    return syms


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
    edges_q = [0, 1, -1, 2, -2, 6434, 16384, -16384, 32767, -32767, 32768, -32768, 32769, -32769,
               49152, 65535, 65536, -65536]  # fmt: skip
    cases = [(a, q) for a in edges_a for q in edges_q]
    for _ in range(3000):
        a = rng.randint(-(1 << 30) + 1, (1 << 30) - 1)
        if rng.random() < 0.3:
            a >>= rng.randint(0, 29)
        q = rng.randint(-32767, 32767) if rng.random() < 0.8 else rng.randint(-65536, 65536)
        cases.append((a, q))
    return cases


OPS = {
    "fx_mul_q15": (1, _cases, _exact),
    "fx_mul32x16": (2, lambda: _mul_cases(False), lambda a, b: _wrap32(a * b)),
    "fx_mul32x16u": (3, lambda: _mul_cases(True), lambda a, b: _wrap32(a * b)),
}


@pytest.mark.parametrize("name", sorted(OPS))
def test_fixed_point_on_the_avr_is_exact(fixed_elf: Path, harness_lib: Path, name: str) -> None:
    op, make_cases, exact = OPS[name]
    syms = _symbols(fixed_elf)
    sim = SimAVR(fixed_elf, lib=harness_lib)
    try:
        sim.run(50000)  # past the start-up code (.bss clearing)

        def put32(addr: int, v: int) -> None:
            for k in range(4):
                sim.write(addr + k, (v >> (8 * k)) & 0xFF)

        def get32(addr: int) -> int:
            v = sum(sim.read(addr + k) << (8 * k) for k in range(4))
            return v - (1 << 32) if v & 0x80000000 else v

        cases = make_cases()
        bad = []
        for i in range(0, len(cases), BATCH):
            batch = cases[i : i + BATCH]
            for j, (a, q) in enumerate(batch):
                put32(syms["fd_t_a"] + 4 * j, a)
                put32(syms["fd_t_q"] + 4 * j, q)
            sim.write(syms["fd_t_n"], len(batch))
            sim.write(syms["fd_t_cmd"], op)
            for _ in range(200):
                sim.run(5000)
                if sim.read(syms["fd_t_cmd"]) == 0:
                    break
            else:
                pytest.fail("the AVR test program did not finish a batch")
            for j, (a, q) in enumerate(batch):
                got = get32(syms["fd_t_r"] + 4 * j)
                if got != exact(a, q):
                    bad.append((a, q, got, exact(a, q)))
        assert not bad, bad[:10]
    finally:
        sim.close()

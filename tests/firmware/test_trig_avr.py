"""The core's sin/cos as compiled for the AVR (simavr) equal the host build's portable C.

trig_sincos_q15 has an AVR-only assembly form (firmware/core/trig.cpp) that the AVR's
trig_sin_q15 / trig_cos_q15 also use; the host build keeps the portable table interpolation.
Both must give the same value for every angle, so host and AVR stay bit-identical: every table
segment (its ends and its middle, in all four quadrants, with the low bytes that the mirror
borrows from) and random angles are compared.
"""

from __future__ import annotations

import random
import shutil
import subprocess
from pathlib import Path

import pytest

from fuzzydrive import native
from fuzzydrive_sim.simavr import SimAVR

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
BATCH = 48


@pytest.fixture(scope="module")
def trig_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    if shutil.which("avr-g++") is None:
        pytest.skip("avr-g++ not installed")
    out = tmp_path_factory.mktemp("trig") / "trig.elf"
    cmd = [
        "avr-g++", "-mmcu=atmega328p", "-DF_CPU=16000000L", "-Os", "-std=gnu++14",
        "-fno-exceptions", "-Wall", "-Wextra", "-Werror", "-mcall-prologues",
        f"-I{ROOT / 'firmware/core'}", f"-I{ROOT / 'firmware/hal/avr'}",
        str(HERE / "trig_selftest.cpp"), str(ROOT / "firmware/core/trig.cpp"),
        str(ROOT / "firmware/core/fixed.cpp"), "-o", str(out),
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


@pytest.mark.parametrize("op", [1, 2], ids=["trig_sincos_q15", "trig_sin_cos_q15"])
def test_sin_cos_on_the_avr_equal_the_host(trig_elf: Path, harness_lib: Path, op: int) -> None:
    lib = native.load()
    syms = _symbols(trig_elf)
    sim = SimAVR(trig_elf, lib=harness_lib)
    try:
        sim.run(50000)  # past the start-up code (.bss clearing)

        def put32(addr: int, v: int) -> None:
            for k in range(4):
                sim.write(addr + k, (v >> (8 * k)) & 0xFF)

        def get32(addr: int) -> int:
            v = sum(sim.read(addr + k) << (8 * k) for k in range(4))
            return v - (1 << 32) if v & 0x80000000 else v

        angles = _angles()
        bad = []
        for i in range(0, len(angles), BATCH):
            batch = angles[i : i + BATCH]
            for j, a in enumerate(batch):
                put32(syms["fd_t_a"] + 4 * j, a)
            sim.write(syms["fd_t_n"], len(batch))
            sim.write(syms["fd_t_cmd"], op)
            for _ in range(200):
                sim.run(5000)
                if sim.read(syms["fd_t_cmd"]) == 0:
                    break
            else:
                pytest.fail("the AVR test program did not finish a batch")
            for j, a in enumerate(batch):
                want = (lib.fd_trig_sin_q15(a), lib.fd_trig_cos_q15(a))
                got = (get32(syms["fd_t_s"] + 4 * j), get32(syms["fd_t_c"] + 4 * j))
                if got != want:
                    bad.append((a, got, want))
        assert not bad, bad[:10]
    finally:
        sim.close()

"""Self-test programs on the simulated ATmega328P (the *_avr.py tests).

A self-test program (tests/firmware/*_selftest.cpp) links core sources built for the AVR with
the firmware's code-generation flags and exposes `fd_t_*` variables: the test writes inputs into
them, sets the command byte `fd_t_cmd` (and the batch size `fd_t_n`), runs the simulator until the
program has cleared the command, and reads the results. This is how the AVR-only code paths
(assembly, libgcc helpers) are compared with the host build and the exact arithmetic.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import pytest

from fuzzydrive_sim.simavr import SimAVR

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CORE = ROOT / "firmware" / "core"
# The firmware's flags that shape the code (firmware/firmware.mk), without LTO and sections.
FLAGS = ("-mmcu=atmega328p", "-DF_CPU=16000000L", "-Os", "-std=gnu++14", "-fno-exceptions",
         "-fno-threadsafe-statics", "-Wall", "-Wextra", "-Werror", "-mcall-prologues",
         "-mstrict-X")  # fmt: skip
INCLUDES = (CORE, ROOT / "firmware" / "hal" / "avr", ROOT / "firmware" / "generated")

C = TypeVar("C")
R = TypeVar("R")


def build(
    tmp_path_factory: pytest.TempPathFactory,
    selftest: str,
    core_sources: Sequence[str],
    extra_flags: Sequence[str] = (),
) -> Path:
    """Compile tests/firmware/<selftest> with firmware/core/<core_sources> for the AVR."""
    if shutil.which("avr-g++") is None:
        pytest.skip("avr-g++ not installed")
    out = tmp_path_factory.mktemp(Path(selftest).stem) / "selftest.elf"
    cmd = ["avr-g++", *FLAGS, *extra_flags, *(f"-I{d}" for d in INCLUDES), str(HERE / selftest)]
    cmd += [str(CORE / s) for s in core_sources] + ["-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.fail(f"{' '.join(cmd)}\n{proc.stderr}")
    return out


def symbols(elf: Path) -> dict[str, int]:
    """Data-space addresses of the program's `fd_t_*` variables."""
    nm = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    syms = {}
    for line in nm.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2].startswith("fd_t_"):
            syms[parts[2]] = int(parts[0], 16) & 0xFFFF  # data space: drop the 0x800000 tag
    return syms


class AvrProgram:
    """One self-test program running in simavr."""

    def __init__(self, elf: Path, lib: Path | None = None) -> None:
        self.sim = SimAVR(elf, lib=lib)
        self.syms = symbols(elf)
        self.sim.run(50_000)  # past the start-up code (.bss clearing)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> AvrProgram:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def put(self, name: str, value: int, size: int = 4, offset: int = 0) -> None:
        """Store `value` little-endian (two's complement) at fd_t_<name> + offset."""
        base = self.syms[name] + offset
        for k in range(size):
            self.sim.write(base + k, (value >> (8 * k)) & 0xFF)

    def get(self, name: str, size: int = 4, offset: int = 0, signed: bool = True) -> int:
        base = self.syms[name] + offset
        v = sum(self.sim.read(base + k) << (8 * k) for k in range(size))
        return v - (1 << (8 * size)) if signed and v >> (8 * size - 1) else v

    def put_bytes(self, name: str, data: bytes, offset: int = 0) -> None:
        for k, b in enumerate(data):
            self.sim.write(self.syms[name] + offset + k, b)

    def get_bytes(self, name: str, n: int, offset: int = 0) -> bytes:
        return bytes(self.sim.read(self.syms[name] + offset + k) for k in range(n))

    def command(self, cmd: int, max_cycles: int = 10_000_000) -> None:
        """Set fd_t_cmd and run until the program clears it (test failure if it never does)."""
        self.sim.write(self.syms["fd_t_cmd"], cmd)
        for _ in range(max_cycles // 5000):
            self.sim.run(5000)
            if self.sim.read(self.syms["fd_t_cmd"]) == 0:
                return
        pytest.fail(f"the AVR test program did not finish command {cmd}")

    def map(
        self,
        cmd: int,
        cases: Sequence[C],
        batch: int,
        write: Callable[[int, C], None],
        read: Callable[[int, C], R],
    ) -> list[R]:
        """Run `cmd` over `cases` in batches: write(j, case) for each, fd_t_n, the command, then
        read(j, case) for each; the results in order."""
        out: list[R] = []
        for i in range(0, len(cases), batch):
            chunk = cases[i : i + batch]
            for j, case in enumerate(chunk):
                write(j, case)
            self.put("fd_t_n", len(chunk), size=1)
            self.command(cmd)
            out += [read(j, case) for j, case in enumerate(chunk)]
        return out

"""Fixtures of the firmware tests: build the ELF and the simavr harness through make, boot."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from fuzzydrive_sim.simavr import SimAVR

from .fwlink import FwLink

ROOT = Path(__file__).resolve().parents[2]
MAKE = ["make", "-s", "--no-print-directory", "-C", str(ROOT), "-f", "firmware/firmware.mk"]


def _need_tools() -> None:
    missing = [t for t in ("avr-g++", "avr-size", "cc") if shutil.which(t) is None]
    if not Path("/usr/include/simavr/sim_avr.h").is_file():
        missing.append("libsimavr-dev")
    if missing:  # only when genuinely absent; CI installs them (tools/apt-packages.txt)
        pytest.skip(f"AVR toolchain / simavr not installed: {', '.join(missing)}")


def make(*targets: str, **variables: str) -> subprocess.CompletedProcess[str]:
    """Run make on firmware/firmware.mk; fail the test with make's output on error."""
    _need_tools()
    args = [*MAKE, *targets, *(f"{k}={v}" for k, v in variables.items())]
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.fail(f"{' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="session")
def harness_lib() -> Path:
    make("harness")
    return ROOT / "build" / "sim" / "libfd_simavr.so"


@pytest.fixture(scope="session")
def firmware_elf(harness_lib: Path) -> Path:
    """The default (L298N) firmware ELF; the flash/RAM budget is checked by its own test."""
    make("firmware-elf")
    return ROOT / "build" / "firmware" / "firmware.elf"


@pytest.fixture(scope="session")
def driver_elf(harness_lib: Path) -> Callable[[str], Path]:
    """ELF built for another motor driver (in build/firmware-<driver>/)."""
    built: dict[str, Path] = {}

    def build(driver: str) -> Path:
        if driver not in built:
            out = f"build/firmware-{driver.lower()}"
            make("firmware-elf", FW_DRIVER=driver, FW_BUILD=out)
            built[driver] = ROOT / out / "firmware.elf"
        return built[driver]

    return build


@pytest.fixture()
def sim(firmware_elf: Path, harness_lib: Path) -> Iterator[SimAVR]:
    s = SimAVR(firmware_elf, lib=harness_lib)
    yield s
    s.close()


@pytest.fixture()
def fw(sim: SimAVR) -> FwLink:
    """Booted firmware: HELLO received."""
    link = FwLink(sim)
    link.boot()
    return link

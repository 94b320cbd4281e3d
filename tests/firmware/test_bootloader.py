"""Flashing through the Uno's real bootloader: Optiboot in simavr, written by the real avrdude.

The board starts in Optiboot (reset vector in the boot section, MCUSR = EXTRF as after the reset
button), `fuzzydrive flash` runs avrdude against its pty, and the loader then starts the image
it wrote, which must answer as the firmware does.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from fuzzydrive_sim.simavr import REG, SimAVR, SimAVRError

from .conftest import ROOT, make
from .fwlink import FwLink

pytestmark = pytest.mark.slow  # avrdude flashing through Optiboot in simavr

BOOT_START = 0x7E00
EXTRF = 0x02
DEBIAN_HEX = Path(
    "/usr/share/arduino/hardware/arduino/avr/bootloaders/optiboot/optiboot_atmega328.hex"
)


@pytest.fixture(scope="module")
def optiboot(harness_lib: Path) -> Path:
    make("bootloader")
    return ROOT / "build" / "bootloader" / "optiboot_atmega328.hex"


def fuzzydrive(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fuzzydrive", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        cwd=ROOT,
    )


def test_the_board_starts_in_the_loader_as_after_a_reset(optiboot: Path, harness_lib: Path) -> None:
    with SimAVR(None, lib=harness_lib, bootloader=optiboot) as sim:
        assert sim.pc == BOOT_START
        assert sim.read(REG["MCUSR"]) & EXTRF
        sim.run_ms(50)
        assert BOOT_START <= sim.pc < 0x8000, "the loader left its section with no host"
        assert sim.uart_read() == b""


def test_with_no_programmer_the_loader_times_out_into_the_application(
    optiboot: Path, firmware_elf: Path, harness_lib: Path
) -> None:
    """An Uno reset with nobody talking: Optiboot's ~1 s watchdog, then the firmware boots."""
    with SimAVR(firmware_elf, lib=harness_lib, bootloader=optiboot) as sim:
        link = FwLink(sim)
        link.run_ms(500)
        assert link.messages == [], "the application ran before the loader's window closed"
        hello = link.boot(timeout_ms=1500)
        assert hello["loop_rate_hz"] == 50
        assert sim.reset_count >= 1, "the loader should leave through a watchdog reset"


def test_a_bootloader_outside_the_boot_section_is_refused(
    harness_lib: Path, tmp_path: Path
) -> None:
    if DEBIAN_HEX.is_file():  # Debian's 532-byte build runs past the end of flash
        with pytest.raises(SimAVRError, match=r"0x7E00\.\.0x8013.*boot-section"):
            SimAVR(None, lib=harness_lib, bootloader=DEBIAN_HEX)
    low = tmp_path / "low.hex"
    low.write_text(":020000000C94", encoding="ascii")  # truncated record: unreadable
    with pytest.raises(SimAVRError, match="cannot read Intel hex"):
        SimAVR(None, lib=harness_lib, bootloader=low)
    with pytest.raises(SimAVRError, match="no such bootloader"):
        SimAVR(None, lib=harness_lib, bootloader=tmp_path / "missing.hex")
    with pytest.raises(SimAVRError, match="nothing to run"):
        SimAVR(None, lib=harness_lib)


@pytest.fixture()
def board(optiboot: Path, tmp_path: Path) -> Iterator[Path]:
    """`fuzzydrive simavr --bootloader` serving an erased Uno on a pty; yields the link path."""
    link = tmp_path / "uno"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzydrive",
            "simavr",
            "--bootloader",
            str(optiboot),
            "--link",
            str(link),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    assert proc.stdout is not None
    pty = proc.stdout.readline().strip()  # printed once the pty and the link exist
    assert pty.startswith("/dev/pts/"), proc.stderr.read() if proc.stderr else pty
    try:
        yield link
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.skipif(shutil.which("avrdude") is None, reason="avrdude not installed")
def test_flash_writes_and_verifies_through_optiboot_then_the_firmware_answers(
    board: Path, firmware_elf: Path
) -> None:
    hex_path = firmware_elf.with_suffix(".hex")
    flashed = fuzzydrive("flash", "--port", str(board), "--hex", str(hex_path))
    assert flashed.returncode == 0, flashed.stderr
    assert "bytes of flash verified" in flashed.stderr
    info = fuzzydrive("info", "--port", str(board), "--json")
    assert info.returncode == 0, info.stderr
    report = json.loads(info.stdout.strip().splitlines()[-1])
    assert report["schema_match"] and report["gain_table_match"], report
    assert report["loop_rate_hz"] == 50
    assert "simulator" not in report["flags"], "that is the host-built core, not the AVR image"
    assert report["status"]["state"] == "disarmed"


def test_flash_dry_run_needs_no_board(firmware_elf: Path) -> None:
    dry = fuzzydrive("flash", "--dry-run", "--hex", str(firmware_elf.with_suffix(".hex")))
    assert dry.returncode == 0, dry.stderr
    assert "-c arduino -P PORT -b 115200 -D -U flash:w:" in dry.stderr

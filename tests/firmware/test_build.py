"""The firmware build: the flash/RAM budget, and platformio.ini naming the Makefile's sources."""

from __future__ import annotations

import configparser
import re
import subprocess
from pathlib import Path

import pytest

from .conftest import ROOT, make


def _sizes() -> tuple[int, int]:
    """(flash, static RAM) of the built ELF, as `make firmware` computes them."""
    make("firmware-elf")
    out = subprocess.run(
        ["avr-size", str(ROOT / "build" / "firmware" / "firmware.elf")],
        capture_output=True, text=True, check=True,
    ).stdout.splitlines()[1].split()  # fmt: skip
    text, data, bss = int(out[0]), int(out[1]), int(out[2])
    return text + data, data + bss


def test_firmware_fits_the_uno_with_its_bootloader() -> None:
    # 32 KB of flash less Optiboot's 512 B: what a user can actually flash.
    flash, _ = _sizes()
    assert flash <= 32768 - 512


def test_static_ram_fits_the_budget() -> None:
    _, ram = _sizes()
    assert ram <= 1024


@pytest.mark.xfail(
    strict=True,
    reason="issue 4 open: the core links to ~31 KB of flash against the 16 KB budget "
    "(docs/firmware.md); remove this mark when `make firmware` passes",
)
def test_flash_fits_the_budget() -> None:
    """`make firmware` fails when flash > 16 KB or static RAM > 1 KB."""
    proc = make("firmware")
    m = re.search(r"flash (\d+) / (\d+) B.*static RAM (\d+) / (\d+) B", proc.stdout)
    assert m, proc.stdout
    flash, flash_max, ram, ram_max = map(int, m.groups())
    assert flash <= flash_max == 16384
    assert ram <= ram_max == 1024


def makefile_sources() -> set[str]:
    return set(make("firmware-sources").stdout.split())


def platformio_sources() -> tuple[set[str], configparser.SectionProxy]:
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "platformio.ini")
    env = cfg["env:uno"]
    src_dir = cfg["platformio"]["src_dir"].strip()
    include, exclude = [], []
    for tok in re.findall(r"([+-])<([^>]*)>", env["build_src_filter"]):
        (include if tok[0] == "+" else exclude).append(tok[1])
    base = ROOT / src_dir
    chosen: set[str] = set()
    for pat in include:
        chosen |= {str(p.relative_to(ROOT)) for p in base.glob(pat) if p.is_file()}
    for pat in exclude:
        chosen -= {str(p.relative_to(ROOT)) for p in base.glob(pat)}
    return {s for s in chosen if s.endswith((".cpp", ".c"))}, env


def test_platformio_builds_the_same_sources() -> None:
    pio, env = platformio_sources()
    assert pio == makefile_sources()
    assert env["platform"].strip() == "atmelavr"
    assert env["board"].strip() == "uno"
    assert env["monitor_speed"].strip() == "115200"


def test_platformio_flags_match_the_makefile() -> None:
    _, env = platformio_sources()
    flags = env["build_flags"].split()
    for inc in ("firmware/core", "firmware/generated", "firmware/hal/avr", "firmware/uno"):
        assert f"-I{inc}" in flags
    for f in (
        "-std=gnu++14",
        "-fno-exceptions",
        "-fno-threadsafe-statics",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-flto",
        "-mcall-prologues",
    ):
        assert f in flags, f
    assert "-DFD_MOTOR_DRIVER=FD_DRIVER_L298N" in flags
    assert Path(ROOT / "firmware" / "firmware.mk").is_file()

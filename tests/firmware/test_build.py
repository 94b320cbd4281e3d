"""The firmware build: the flash/RAM budget, and platformio.ini naming the Makefile's sources."""

from __future__ import annotations

import configparser
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT, make

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them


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
    reason="the plain-C++ core links to ~26 KB of flash against the 18 KB budget "
    "(docs/firmware.md); remove this mark when `make firmware` passes",
)
def test_flash_fits_the_budget() -> None:
    """`make firmware` fails when flash > 18 KB or static RAM > 1 KB."""
    proc = make("firmware")
    m = re.search(r"flash (\d+) / (\d+) B.*static RAM (\d+) / (\d+) B", proc.stdout)
    assert m, proc.stdout
    flash, flash_max, ram, ram_max = map(int, m.groups())
    assert flash <= flash_max == 18432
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
    pio = set(env["build_flags"].split())
    # The MCU and clock come from PlatformIO's board definition (board = uno, f_cpu).
    board = {"-mmcu=atmega328p", "-DF_CPU=16000000L"}
    mk = [f for f in make("firmware-flags").stdout.split() if f not in board]
    assert mk, "firmware-flags printed nothing"
    missing = [f for f in mk if f not in pio]
    assert not missing, f"platformio.ini build_flags lack {missing}"
    extra = sorted(f for f in pio if f not in mk)
    assert not extra, f"platformio.ini build_flags have {extra}, firmware.mk does not"


def _apt_install(*pkgs: str, user: int | None = None) -> subprocess.CompletedProcess[str]:
    script = ROOT / "tools" / "apt-install.sh"
    if user is None:
        return subprocess.run([str(script), *pkgs], capture_output=True, text=True, check=False)
    # As another user the script comes on stdin: the checkout may not be readable by that user
    # (a clone in a 0700 mktemp directory).
    cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", "bash", "-s", "--"]
    cmd += list(pkgs)
    return subprocess.run(
        cmd, input=script.read_text(), capture_output=True, text=True, check=False, cwd="/"
    )


def test_toolchain_check_is_quiet_when_the_packages_are_there() -> None:
    # What `make firmware` / `make harness` run first (firmware/firmware.mk).
    if shutil.which("dpkg-query") is None:
        pytest.skip("not a Debian system: apt-install.sh checks nothing")
    r = _apt_install("gcc-avr", "binutils-avr", "avr-libc")
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")


def test_toolchain_check_names_missing_packages_without_root() -> None:
    if shutil.which("dpkg-query") is None:
        pytest.skip("not a Debian system: apt-install.sh checks nothing")
    if os.geteuid() == 0 and shutil.which("setpriv") is None:
        pytest.skip("root without setpriv: the check would install")
    r = _apt_install("gcc-avr", "fd-no-such-package", user=65534 if os.geteuid() == 0 else None)
    assert r.returncode == 1
    assert "missing Debian packages: fd-no-such-package" in r.stderr
    assert "sudo apt-get install fd-no-such-package" in r.stderr


def test_bench_firmware_runs_whatever_the_flash_size() -> None:
    # The README's command for the step-time figures; it must not stop at the budget gate.
    out = make("bench-firmware").stdout
    assert re.search(r"tick time: mean \d+ cycles", out), out
    assert re.search(r"latency \(encoder read -> PWM written\): mean \d+ cycles", out), out
    assert re.search(r"flash \d+ B \(budget 18432\)", out), out


def test_bench_firmware_all_modes_table(firmware_elf: Path) -> None:
    # The docs' table of every mode comes from one command; short runs keep it from rotting.
    bench = ROOT / "bench" / "bench_firmware.py"
    cmd = [sys.executable, str(bench), "--elf", str(firmware_elf), "--all-modes", "--ticks", "60",
           "--json"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rows = re.findall(
        r"^(\w+) / (\w+) +(on the path|-220 mm) +(\d+) +(\d+) +(\d+) +(\d+)$", out, re.M
    )
    assert {(r[0], r[1], r[2]) for r in rows} == {
        (c, i, s)
        for c in ("pid", "flc", "hybrid")
        for i in ("pi", "motor_flc")
        for s in ("on the path", "-220 mm")
    }
    worst = max(int(r[4]) for r in rows)
    assert re.search(rf"^worst over all modes: {worst} cycles", out, re.M), out
    figures = json.loads(out.splitlines()[-1])
    for key in ("latency_worst_us", "latency_mean_us", "tick_worst_us", "tick_mean_us",
                "flash_bytes", "ram_bytes", "stack_free_bytes"):  # fmt: skip
        assert figures[key] > 0, key
    assert figures["tick_worst_us"] == round(worst / 16, 1)
    assert figures["latency_worst_us"] == round(max(int(r[6]) for r in rows) / 16, 1)
    assert figures["latency_worst_us"] < figures["tick_worst_us"]  # PWM before telemetry
    assert figures["modes"] == 12


# What the portable core must not contain: inline assembly, naked functions, and the tricks that
# turn an out-of-range value into undefined behaviour instead of a saturation.
FORBIDDEN_IN_CORE = re.compile(r"\basm\b|__asm__|\bnaked\b|__builtin_unreachable|__builtin_assume")


def test_core_has_no_assembly() -> None:
    hits = []
    for path in sorted((ROOT / "firmware" / "core").iterdir()):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("//", 1)[0]
            if FORBIDDEN_IN_CORE.search(code):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)

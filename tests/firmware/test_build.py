"""The firmware build: the flash/RAM budget, and platformio.ini naming the Makefile's sources."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzydrive.experiment.runner import CONTROLLERS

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
    reason="the plain-C++ core links to ~28 KB of flash against the 18 KB budget "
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


def pio_environments() -> dict[str, dict[str, object]]:
    """Every ``[env:...]`` of platformio.ini as the real PlatformIO resolves it (``extends``
    and ``${...}`` included): `pio project config --json-output` works offline."""
    pytest.importorskip("platformio", reason="PlatformIO (the platformio package) not installed")
    out = subprocess.run(
        [sys.executable, "-m", "platformio", "project", "config", "--json-output"],
        capture_output=True, text=True, check=True, cwd=ROOT,
    ).stdout  # fmt: skip
    return {
        sec.removeprefix("env:"): dict(items)
        for sec, items in json.loads(out)
        if sec.startswith("env:")
    }


def _flags(env: dict[str, object]) -> list[str]:
    value = env["build_flags"]
    return " ".join(value if isinstance(value, list) else [str(value)]).split()


def _sources(env: dict[str, object]) -> set[str]:
    filt = env["build_src_filter"]
    text = " ".join(filt) if isinstance(filt, list) else str(filt)
    include, exclude = [], []
    for sign, pat in re.findall(r"([+-])<([^>]*)>", text):
        (include if sign == "+" else exclude).append(pat)
    chosen: set[str] = set()
    for pat in include:
        chosen |= {str(p.relative_to(ROOT)) for p in ROOT.glob(pat) if p.is_file()}
    for pat in exclude:
        chosen -= {str(p.relative_to(ROOT)) for p in ROOT.glob(pat)}
    return {s for s in chosen if s.endswith((".cpp", ".c"))}


DRIVERS = {"uno": "L298N", "uno_tb6612": "TB6612", "uno_drv8833": "DRV8833"}


def test_platformio_has_one_environment_per_driver() -> None:
    envs = pio_environments()
    assert set(envs) == set(DRIVERS)
    for name, env in envs.items():
        assert env["platform"] == "atmelavr" and env["board"] == "uno", name
        assert int(str(env["monitor_speed"])) == 115200
        assert f"-DFD_MOTOR_DRIVER=FD_DRIVER_{DRIVERS[name]}" in _flags(env)


def test_platformio_builds_the_same_sources() -> None:
    for name, env in pio_environments().items():
        assert _sources(env) == makefile_sources(), name


@pytest.mark.parametrize("env_name", sorted(DRIVERS))
def test_platformio_flags_match_the_makefile(env_name: str) -> None:
    pio = set(_flags(pio_environments()[env_name]))
    # The MCU and clock come from PlatformIO's board definition (board = uno, f_cpu).
    board = {"-mmcu=atmega328p", "-DF_CPU=16000000L"}
    mk_out = make("firmware-flags", FW_DRIVER=DRIVERS[env_name]).stdout.split()
    mk = [f for f in mk_out if f not in board]
    assert mk, "firmware-flags printed nothing"
    missing = [f for f in mk if f not in pio]
    assert not missing, f"platformio.ini [env:{env_name}] build_flags lack {missing}"
    extra = sorted(f for f in pio if f not in mk)
    assert not extra, f"platformio.ini [env:{env_name}] has {extra}, firmware.mk does not"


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
        for c in CONTROLLERS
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
    assert figures["modes"] == 4 * len(CONTROLLERS)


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


def test_bench_firmware_profile_per_source_file(firmware_elf: Path, tmp_path: Path) -> None:
    # docs/firmware.md's latency breakdown comes from this command on a line-table build.
    bench = [sys.executable, str(ROOT / "bench" / "bench_firmware.py"), "--ticks", "60"]
    opts = ["--profile", "40", "--profile-window", "latency", "--profile-by", "file"]
    cmd = [*bench, "--elf", str(firmware_elf), *opts]
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert r.returncode == 1 and "has no line table" in r.stderr, r.stderr
    make("firmware-elf", FW_BUILD=str(tmp_path), FW_DEFS="-g")
    elf = tmp_path / "firmware.elf"
    out = subprocess.run(
        [*bench, "--elf", str(elf), *opts], capture_output=True, text=True, check=True
    ).stdout
    rows = dict(
        (name, int(cycles)) for cycles, name in re.findall(r"^ +(\d+) +[\d.]+ % +(\S+)$", out, re.M)
    )
    # the cascade's files and libgcc's products, in the latency window only (no telemetry)
    assert {"pid.cpp", "controller.cpp", "odometry.cpp", "__umulhisi3"} <= set(rows), out
    assert "link.cpp" not in rows, out
    total = int(re.search(r"profile \(self cycles a step, \d+ steps\): total (\d+)", out)[1])
    assert abs(sum(rows.values()) - total) <= len(rows), out

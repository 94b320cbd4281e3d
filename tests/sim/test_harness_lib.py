"""Where the simavr harness library comes from (`fuzzydrive_sim.harness`)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from fuzzydrive_sim import harness
from fuzzydrive_sim.resources import harness_sources
from fuzzydrive_sim.simavr import HarnessMissingError, SimAVR, find_library

from ..firmware.conftest import make
from .helpers import ROOT


def _make_var(name: str) -> str:
    text = (ROOT / "firmware" / "firmware.mk").read_text().replace("\\\n", " ")
    m = re.search(rf"^{name}\s*:?=\s*(.*)$", text, re.MULTILINE)
    assert m is not None, name
    return " ".join(m.group(1).split())


def test_the_flags_are_those_of_make_harness() -> None:
    assert _make_var("FW_SIM_CFLAGS") == harness.CFLAGS
    assert _make_var("FW_SIM_LIBS") == harness.LIBS


@pytest.mark.slow
def test_the_packaged_sources_build_a_library_that_runs_the_firmware(tmp_path: Path) -> None:
    make("firmware-elf")
    lib = harness.build_library(tmp_path)
    assert lib.is_file() and lib.is_relative_to(tmp_path)
    assert harness.build_library(tmp_path) == lib  # built once per source hash
    assert [p.name for p in lib.parent.iterdir()] == [harness.LIBNAME]  # no temporary left
    sim = SimAVR(ROOT / "build" / "firmware" / "firmware.elf", lib=lib)
    sim.run_ms(100)
    assert sim.uart_read()  # the boot HELLO and telemetry


def test_the_environment_wins_and_a_wrong_one_is_one_clear_error(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(harness.ENV, str(tmp_path / "nope.so"))
    with pytest.raises(HarnessMissingError, match=r"FUZZYDRIVE_SIMAVR_LIB=.*no such file"):
        find_library()
    lib = tmp_path / "mine.so"
    lib.write_bytes(b"")
    monkeypatch.setenv(harness.ENV, str(lib))
    assert find_library() == lib


def test_the_checkout_build_is_used_when_current() -> None:
    make("harness")
    lib = ROOT / "build" / "sim" / harness.LIBNAME
    assert harness.checkout_library() == lib
    old = max(p.stat().st_mtime for p in harness_sources())
    os.utime(lib, (old - 10, old - 10))  # older than its sources: stale, not used
    try:
        assert harness.checkout_library() is None
    finally:
        make("harness")  # make rebuilds it (older than its sources)
    assert harness.checkout_library() == lib


def test_an_unwritable_cache_is_one_clear_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("a regular file, not a folder")
    with pytest.raises(harness.HarnessUnavailable, match=r"cannot build .* in .*file"):
        harness.build_library(tmp_path / "file" / "cache")

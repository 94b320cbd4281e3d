"""The wheel is the product: built, installed into a fresh venv outside the checkout, it runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow  # a wheel build and a venv with numpy, scipy, matplotlib


def _run(
    argv: list[str], cwd: Path, timeout: float = 600, env: dict[str, str] | None = None
) -> str:
    skip = ("PYTHON", "VIRTUAL_ENV", "FUZZYDRIVE_SIMAVR_LIB")
    env = {k: v for k, v in os.environ.items() if not k.startswith(skip)} | (env or {})
    r = subprocess.run(
        argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    assert r.returncode == 0, f"{argv}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r.stdout


def test_the_wheel_installed_elsewhere_runs_the_demo_and_the_engine(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(ROOT)],
        tmp_path,
    )
    (wheel,) = dist.glob("fuzzydrive-*.whl")
    venv = tmp_path / "venv"
    _run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", str(venv)], tmp_path)
    py, fd = venv / "bin" / "python", venv / "bin" / "fuzzydrive"
    _run([str(py), "-m", "pip", "install", "-q", str(wheel)], tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run(
        [str(py), "-c", "import fuzzydrive, fuzzydrive_sim; print(fuzzydrive.__file__)"], work
    )
    assert Path(where.strip()).is_relative_to(venv)  # the installed copy, not the checkout
    version = _run(
        [str(py), "-c", "import importlib.metadata as m; print(m.version('fuzzydrive'))"], work
    )
    assert _run([str(fd), "--version"], work).split() == ["fuzzydrive", version.strip()]
    demo = _run([str(fd), "demo", "--quick", "--out", "q"], work)
    assert "100 " in demo and "2.7276" in demo  # Table 5 at 100 RPM: the packaged motor rules
    assert "done: average tracking error" in demo  # a run of the simulator and its native core
    assert (work / "q" / "paper_gains.png").is_file()
    out = _run([str(fd), "fis", "eval", "paper_gains", "0", "0"], work)
    assert "output dKp = 1" in out  # the rule base's centre: unit factors
    # The real firmware in simavr from the wheel: the harness is built from the packaged
    # sources into the user's cache on first use (no checkout, no `make harness`).
    elf = ROOT / "build" / "firmware" / "firmware.elf"
    if elf.is_file():
        code = (
            "from fuzzydrive_sim.simavr import SimAVR, find_library\n"
            f"s = SimAVR({str(elf)!r})\n"
            "s.run_ms(100)\n"
            "print(find_library(), len(s.uart_read()))\n"
        )
        cache = tmp_path / "cache"
        lib, n = _run([str(py), "-c", code], work, env={"XDG_CACHE_HOME": str(cache)}).split()
        assert Path(lib).is_relative_to(cache) and int(n) > 0

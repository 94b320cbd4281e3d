"""fx_asr / fx_lsr: the two-halves forms (cheap on the AVR) equal the plain shifts for every
count, on the host (the lock-step test compares the AVR build with the host build).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


@pytest.mark.slow
def test_two_halves_shifts_equal_plain_shifts(tmp_path: Path) -> None:
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no host C++ compiler")
    exe = tmp_path / "shifts"
    src = HERE / "shifts_check.cpp"
    cmd = [cxx, "-std=c++14", "-O2", "-Wall", "-Wextra", "-Werror",
           f"-I{ROOT / 'firmware/core'}", str(src), "-o", str(exe)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert out.returncode == 0 and out.stdout.strip() == "0", out.stdout

"""fx_asr / fx_lsr: the byte-move forms the AVR uses equal the plain shifts for every count.

fixed.h compiles the byte-move variant on the AVR (and on the host with FD_FORCE_BYTE_SHIFTS);
the host library uses plain shifts, so host and AVR stay bit-identical only if the two agree.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


@pytest.mark.slow
def test_byte_move_shifts_equal_plain_shifts(tmp_path: Path) -> None:
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no host C++ compiler")
    exe = tmp_path / "byte_shifts"
    src = HERE / "byte_shifts_check.cpp"
    cmd = [cxx, "-std=c++14", "-O2", "-Wall", "-Wextra", "-Werror", "-DFD_FORCE_BYTE_SHIFTS",
           f"-I{ROOT / 'firmware/core'}", str(src), "-o", str(exe)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert out.returncode == 0 and out.stdout.strip() == "0", out.stdout

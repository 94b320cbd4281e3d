"""The telemetry conversions in firmware/core/app.cpp equal their plain forms.

send_telemetry's q-format conversions (q10_to_mm16, b32_to_mrad, q4_to_mm, q3_to_mm,
q10_to_milli, ki_t_to_milli, q13_to_milli) are written to avoid 32-bit work the result does not
need; telemetry_conv_selftest.cpp includes app.cpp and compares them with the plain forms they
replace, exhaustively where the argument has few enough distinct results and on every boundary
otherwise. The code is portable C, the same on the AVR, and the lock-step test checks the AVR
build's telemetry against the host core's.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
FW = HERE.parents[1] / "firmware"


@pytest.mark.slow
def test_telemetry_conversions_equal_the_plain_forms(tmp_path: Path) -> None:
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no host C++ compiler")
    core = [str(p) for p in sorted((FW / "core").glob("*.cpp")) if p.name != "app.cpp"]
    exe = tmp_path / "conv"
    cmd = [cxx, "-std=c++14", "-O2", "-Wall", "-Wextra", "-Werror",
           "-DFD_HOST=1", f"-I{FW / 'core'}", f"-I{FW / 'generated'}", f"-I{FW / 'hal/host'}",
           str(HERE / "telemetry_conv_selftest.cpp"), *core, "-o", str(exe)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=False, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stdout

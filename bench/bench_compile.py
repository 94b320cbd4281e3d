"""Benchmark: how long compiling the paper's rule base takes (prints numbers; not a test).

Run: .venv/bin/python bench/bench_compile.py   (or `make bench`)
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from fuzzydrive.compiler import DEFAULT_EVAL_GRID, DEFAULT_GRID, compile_table, measure_error
from fuzzydrive.fuzzy import Engine, read_fis

ROOT = Path(__file__).resolve().parent.parent


def _time(fn: object, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    fis = read_fis(ROOT / "rules" / "paper_gains.fis")
    table = _time(lambda: compile_table(fis, DEFAULT_GRID), 10)
    t = compile_table(fis, DEFAULT_GRID)
    report = _time(lambda: measure_error(t, DEFAULT_EVAL_GRID), 5)
    print(f"paper_gains.fis, grid {DEFAULT_GRID}x{DEFAULT_GRID} int16:")
    print(f"  sample + quantise table : median {statistics.median(table) * 1e3:7.1f} ms")
    print(
        f"  error report {DEFAULT_EVAL_GRID}x{DEFAULT_EVAL_GRID}   : "
        f"median {statistics.median(report) * 1e3:7.1f} ms"
    )
    # The whole command as a user runs it (process start, imports, report, header).
    header = ROOT / "firmware" / "generated" / "gain_table.h"
    fis_path = ROOT / "rules" / "paper_gains.fis"
    cmd = [sys.executable, "-m", "fuzzydrive", "compile", str(fis_path), "-o", str(header)]
    cmd += ["--check", "-q"]
    wall = _time(lambda: subprocess.run(cmd, check=True), 3)
    print(
        f"  `fuzzydrive compile --check` wall time: median {statistics.median(wall):.2f} s "
        "(target < 2 s)"
    )
    eng = Engine(fis)
    xs = np.random.default_rng(0).uniform(-1, 1, (20000, 2))
    batch = _time(lambda: eng.batch(xs), 3)
    print(f"  engine throughput: {xs.shape[0] / min(batch):,.0f} evaluations/s (batch of 20000)")


if __name__ == "__main__":
    main()

"""Host cost of one full 50 Hz step of the native core (hybrid mode on the 1 m circle, telemetry
encoding included): mean and p99 in ns, timed inside the library (no ctypes overhead), plus the
cost seen from Python through ctypes. Not a test; the AVR cost is measured in the firmware issue.

Run: .venv/bin/python bench/bench_core_step.py [steps]
"""

from __future__ import annotations

import ctypes
import sys
import time

import numpy as np

from fuzzydrive.native import Core, load
from fuzzydrive.protocol.trajectory import TrajectorySpec


def _core(mode: int) -> Core:
    core = Core()
    core.param_set(24, mode)
    core.arm()
    core.step(0, 0)
    core.start(TrajectorySpec("circle", 0.2, radius_m=0.5, laps=0))  # endless 1 m circle
    core.set_pose(0.0, -0.22, 0.0)
    return core


def main(argv: list[str]) -> int:
    steps = int(argv[1]) if len(argv) > 1 else 200_000
    lib = load()
    for name, mode in (("pid", 0), ("flc", 1), ("hybrid", 2)):
        core = _core(mode)
        ns = (ctypes.c_uint32 * steps)()
        lib.fd_bench_steps(core._ptr, steps, ns)
        arr = np.frombuffer(ns, dtype=np.uint32)[steps // 10 :]  # skip warm-up
        print(
            f"{name:7s} in-library: mean {arr.mean():7.0f} ns  p99 {np.percentile(arr, 99):7.0f} ns"
            f"  ({len(arr)} steps)"
        )
    core = _core(2)
    n = min(steps, 50_000)
    t0 = time.perf_counter_ns()
    for k in range(n):
        core.step(k, k)
        core.take_tx()
    dt = (time.perf_counter_ns() - t0) / n
    print(f"hybrid  via ctypes (step + take_tx): mean {dt:7.0f} ns")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""Simulator speed: simulated seconds per wall second, in-process (sim://) and over the pty.

The hybrid controller on the 1 m circle (arm, SET_MODE hybrid, START_TRAJECTORY circle
r = 500 mm, v = 200 mm/s, all through protocol commands), speed max; the reader decodes
every frame (as a logging host tool would). Run: ``.venv/bin/python bench/bench_sim.py``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import serial

from fuzzydrive.experiment.scenarios import Scenario
from fuzzydrive.protocol import DEFAULT as CODEC
from fuzzydrive_sim.robot import build_robot
from fuzzydrive_sim.urls import register

ROOT = Path(__file__).resolve().parents[1]
E = CODEC.enums


def commands() -> bytes:
    """ARM, SET_MODE hybrid, START_TRAJECTORY circle r=500 mm v=200 mm/s (endless, on the path)."""
    circle = Scenario("circle", laps=0, offset_y_m=0.0).start_fields()
    return (
        CODEC.encode_frame("ARM", 1)
        + CODEC.encode_frame("SET_MODE", 2, controller=int(E["ControllerMode"]["HYBRID"]), inner=0)
        + CODEC.encode_frame("START_TRAJECTORY", 3, **circle)
    )


def consume(port: serial.SerialBase, sim_s: float) -> tuple[float, int, float]:
    """Read and decode until ``sim_s`` of telemetry; (wall s, frames, last cross-track [mm])."""
    dec = CODEC.decoder()
    port.write(commands())
    t_end_ms = int(sim_s * 1000)
    frames = 0
    last_t = -1
    e_y = 0.0
    t0 = time.perf_counter()
    while last_t < t_end_ms:
        for m in dec.feed(port.read(4096)):
            frames += 1
            if m.name == "TELEMETRY":
                last_t = m["t_ms"]
                e_y = float(m["e_y_mm"])
    return time.perf_counter() - t0, frames, e_y


def bench_inprocess(sim_s: float, seed: int) -> float:
    register()
    with serial.serial_for_url(f"sim://?seed={seed}&speed=max", timeout=1) as s:
        wall, frames, e_y = consume(s, sim_s)
    x = sim_s / wall
    print(
        f"sim:// in-process : {x:7.1f}x real time  ({sim_s:.0f} s in {wall:.2f} s, "
        f"{frames} frames, final e_y {e_y:+.0f} mm)"
    )
    return x


def bench_inprocess_raw(sim_s: float, seed: int) -> float:
    """The same, reading raw bytes without decoding them (the robot's own cost)."""
    register()
    with serial.serial_for_url(f"sim://?seed={seed}&speed=max", timeout=1) as s:
        s.write(commands())
        robot = s.robot
        n = 0
        t0 = time.perf_counter()
        while robot.t_s < sim_s:
            n += len(s.read(4096))
        wall = time.perf_counter() - t0
    x = sim_s / wall
    print(f"sim:// raw bytes  : {x:7.1f}x real time  ({sim_s:.0f} s in {wall:.2f} s, {n} B)")
    return x


def bench_pty(sim_s: float, seed: int) -> float:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "sim"), str(ROOT / "host"), env.get("PYTHONPATH", "")]
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzydrive_sim.cli", "--speed", "max", "--seed", str(seed)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        with serial.Serial(port, 115200, timeout=1) as s:
            wall, frames, e_y = consume(s, sim_s)
    finally:
        proc.terminate()
        proc.wait(10)
    x = sim_s / wall
    print(
        f"pty (subprocess)  : {x:7.1f}x real time  ({sim_s:.0f} s in {wall:.2f} s, "
        f"{frames} frames, final e_y {e_y:+.0f} mm)"
    )
    return x


def bench_parts(ticks: int = 5000) -> None:
    r = build_robot(seed=1)
    r.receive(commands())
    r.run(1.0)
    t0 = time.perf_counter()
    for _ in range(ticks):
        r.tick()
    robot_us = (time.perf_counter() - t0) / ticks * 1e6
    p = r.plant
    t0 = time.perf_counter()
    for _ in range(ticks):
        p.advance(120, 140)
    plant_us = (time.perf_counter() - t0) / ticks * 1e6
    core = r.core
    t0 = time.perf_counter()
    for _ in range(ticks):
        core.step(0, 0, 0)
        core.take_tx()
    core_us = (time.perf_counter() - t0) / ticks * 1e6
    print(
        f"per 20 ms tick    : robot {robot_us:.1f} us (plant {plant_us:.1f} us, "
        f"core step+tx {core_us:.1f} us) -> {20000 / robot_us:.0f}x without a reader"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0, help="simulated seconds per run")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    bench_parts()
    x = bench_inprocess(args.seconds, args.seed)
    bench_inprocess_raw(args.seconds, args.seed)
    bench_pty(args.seconds, args.seed)
    print(f"target >= 100x in-process: {'met' if x >= 100 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

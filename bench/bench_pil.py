"""Processor in the loop: speed of one PIL robot, and the wall time of a 30-seed PIL experiment.

    .venv/bin/python bench/bench_pil.py                 # both (the experiment takes minutes)
    .venv/bin/python bench/bench_pil.py --no-experiment # the speed figures only
    .venv/bin/python bench/bench_pil.py --seeds 3       # a quicker experiment

Speed: the firmware ELF in simavr around the simulator's plant (`fuzzydrive_sim.pil`), the
hybrid controller on the circle from the 0.22 m offset under the `all` disturbances, at
``speed=max``: the robot alone (ticks as fast as they run), and through the ``simavr://`` port
with the host decoding every frame; the bare MCU (no plant) for reference; the firmware's own
``exec_us`` (TELEMETRY_DIAG) while the trajectory runs. Target: >= 5x real time.

Experiment: ``fuzzydrive experiment --engine avr`` with its defaults (both paths, pid/flc/hybrid,
nominal and all) over 30 seeds on ``--jobs 2``. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import serial

from fuzzydrive.experiment.core import Plan, run_experiment
from fuzzydrive.experiment.scenarios import make_scenarios
from fuzzydrive.protocol import DEFAULT
from fuzzydrive.protocol.trajectory import TrajectorySpec
from fuzzydrive_sim.pil import build_pil_robot
from fuzzydrive_sim.simavr import SimAVR
from fuzzydrive_sim.urls import register

ROOT = Path(__file__).resolve().parents[1]
ELF = ROOT / "build" / "firmware" / "firmware.elf"
TARGET_X = 5.0
E = DEFAULT.enums
HOST_TIMEOUT = DEFAULT.schema.param("host_timeout").id


def commands() -> list[bytes]:
    """host_timeout off (this script sends nothing after the start), ARM, hybrid, circle."""
    return [
        DEFAULT.encode_frame("PARAM_SET", 0, id=HOST_TIMEOUT, value=0),
        DEFAULT.encode_frame("ARM", 1),
        DEFAULT.encode_frame("SET_MODE", 2, controller=int(E["ControllerMode"]["HYBRID"]), inner=0),
        DEFAULT.encode_frame(
            "START_TRAJECTORY",
            3,
            **TrajectorySpec("circle", 0.2, radius_m=0.5, laps=0, offset_y_m=-0.22).wire_fields(),
        ),
    ]


def robot_alone(elf: Path, seconds: float) -> dict[str, float]:
    r = build_pil_robot(elf=elf, seed=1, disturbance="all")
    dec = DEFAULT.decoder()
    dec.feed(r.take_boot())
    cmds = commands()
    n = round(seconds * 50)
    execs: list[int] = []
    t0 = time.perf_counter()
    for k in range(n):
        if k < len(cmds):
            r.receive(cmds[k])  # one a tick, as a host waiting for each ACK
        for m in dec.feed(r.tick()):
            if m.name == "TELEMETRY_DIAG" and int(m["traj_kind"]) != 0:
                execs.append(int(m["exec_us"]))
    wall = time.perf_counter() - t0
    r.close()
    return {
        "x": seconds / wall,
        "wall_s": wall,
        "exec_us_mean": sum(execs) / len(execs),
        "exec_us_worst": max(execs),
        "exec_samples": len(execs),
    }


def through_url(elf: Path, seconds: float) -> dict[str, float]:
    register()
    dec = DEFAULT.decoder()
    frames = 0
    t0 = time.perf_counter()
    with serial.serial_for_url(f"simavr://?elf={elf}&seed=1&speed=max&disturbance=all") as s:
        s.timeout = 0.02  # simulated seconds: one tick
        for c in commands():
            s.write(c)
            frames += len(dec.feed(s.read(4096)))
        last_t = 0
        while last_t < seconds * 1000 - 20:
            for m in dec.feed(s.read(4096)):
                frames += 1
                if m.name == "TELEMETRY":
                    last_t = int(m["t_ms"])
    wall = time.perf_counter() - t0
    return {"x": seconds / wall, "wall_s": wall, "frames": frames}


def bare(elf: Path, seconds: float) -> float:
    with SimAVR(elf) as s:
        t0 = time.perf_counter()
        s.run_ms(seconds * 1000)
        return seconds / (time.perf_counter() - t0)


def experiment(elf: Path, seeds: int, jobs: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="fd-bench-pil-") as tmp:
        plan = Plan(
            make_scenarios("all"),
            ["pid", "flc", "hybrid"],
            ["nominal", "all"],
            list(range(1, seeds + 1)),
            Path(tmp),
            engine="avr",
            elf=str(elf),
        )
        n = len(plan.specs())
        t0 = time.perf_counter()
        agg, results = run_experiment(plan, jobs=jobs, progress=sys.stderr)
        wall = time.perf_counter() - t0
    sim_s = sum(float(r.metrics.get("duration_s") or 0.0) for r in results)
    ex = agg.exec_time
    return {
        "runs": n,
        "failed": agg.failed_runs,
        "wall_s": wall,
        "simulated_s": sim_s,
        "exec_us_mean": {c: v.exec_us_mean for c, v in ex.items()},
        "exec_us_worst": {c: v.exec_us_worst for c, v in ex.items()},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", type=Path, default=ELF)
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per speed run")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-experiment", action="store_true")
    args = ap.parse_args()
    if not args.elf.is_file():
        print(f"bench_pil: {args.elf}: no such ELF (make firmware-elf harness)", file=sys.stderr)
        return 2
    alone = robot_alone(args.elf, args.seconds)
    url = through_url(args.elf, args.seconds)
    mcu = bare(args.elf, args.seconds)
    print(
        f"PIL robot alone     : {alone['x']:6.1f}x real time ({args.seconds:.0f} s in "
        f"{alone['wall_s']:.2f} s; hybrid, circle from the 0.22 m offset, all disturbances)"
    )
    print(f"simavr:// + decoder : {url['x']:6.1f}x real time ({url['frames']} frames decoded)")
    print(f"bare MCU, no plant  : {mcu:6.1f}x real time (reference)")
    print(
        f"exec_us while moving: mean {alone['exec_us_mean']:.0f} us, worst "
        f"{alone['exec_us_worst']} us ({alone['exec_samples']} TELEMETRY_DIAG samples)"
    )
    met = "met" if alone["x"] >= TARGET_X else "NOT met"
    print(f"target              : >= {TARGET_X:.0f}x -> {met}")
    out: dict[str, object] = {
        "pil_x_real_time": round(alone["x"], 2),
        "pil_url_x_real_time": round(url["x"], 2),
        "bare_mcu_x_real_time": round(mcu, 2),
        "exec_us_mean_moving": round(alone["exec_us_mean"], 1),
        "exec_us_worst_moving": alone["exec_us_worst"],
        "cpus": os.cpu_count(),
    }
    if not args.no_experiment:
        e = experiment(args.elf, args.seeds, args.jobs)
        print(
            f"experiment --engine avr: {args.seeds} seeds, {e['runs']} runs ({e['failed']} "
            f"failed) in {e['wall_s']:.0f} s on --jobs {args.jobs}; {e['simulated_s']:.0f} s "
            f"simulated ({e['simulated_s'] / e['wall_s']:.1f}x real time overall)"
        )
        out |= {
            "experiment_seeds": args.seeds,
            "experiment_jobs": args.jobs,
            "experiment_runs": e["runs"],
            "experiment_failed": e["failed"],
            "experiment_wall_s": round(e["wall_s"], 1),
            "experiment_exec_us_mean": e["exec_us_mean"],
            "experiment_exec_us_worst": e["exec_us_worst"],
        }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

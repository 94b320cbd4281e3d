"""Step timing of the real firmware in simavr: the hybrid controller tracking a circle.

Arms the robot, starts a circle (r = 500 mm, v = 200 mm/s, counter-clockwise) and feeds both
encoders from a first-order motor model driven by the firmware's own PWM (read from OCR0A/B and
the direction pins every tick). The step is timed cycle-exactly from the D13 (PB5) pulse the
firmware raises around it. Prints cycles and microseconds (mean, worst) and avr-size figures.

Run: ``make bench-firmware``, or
``python bench/bench_firmware.py --elf build/firmware/firmware.elf`` (``--controller`` and
``--inner`` select the modes; ``--disarmed``: never ARM, the step is then odometry, the idle
reference and telemetry; ``--profile N``: the N functions that take most of the step;
``--all-modes``: every controller and inner mode, on the path and from -220 mm, and the worst).
"""

from __future__ import annotations

import argparse
import itertools
import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from fuzzydrive.experiment.scenarios import Scenario
from fuzzydrive.protocol import DEFAULT
from fuzzydrive.protocol.codec import Message
from fuzzydrive_sim.simavr import SimAVR

F_CPU = 16_000_000
TICK = F_CPU // 50
WHEEL_MM = 85.0
EDGES_PER_REV = 1440  # 360 PPR, x4
V_MAX_MM_S = 350 / 60 * math.pi * WHEEL_MM  # 350 RPM at full duty
TAU_S = 0.08  # motor time constant
DEADBAND = 20  # duty/255 that does not move the wheel


def duty(sim: SimAVR, ocr: str, com_bit: int, fwd_bit: int) -> float:
    if not (sim.read("TCCR0A") >> com_bit) & 1:
        return 0.0
    d = sim.read(ocr)
    return float(d if (sim.read("PORTB") >> fwd_bit) & 1 else -d)


def wheel_target(d: float) -> float:
    if abs(d) <= DEADBAND:
        return 0.0
    return math.copysign((abs(d) - DEADBAND) / (255 - DEADBAND) * V_MAX_MM_S, d)


def avr_size(elf: Path) -> tuple[int, int]:
    out = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in out.stdout.splitlines()[1].split()[:3])
    return text + data, data + bss


@dataclass(frozen=True)
class Run:
    controller: str = "hybrid"
    inner: str = "pi"
    offset_y_mm: int = 0
    disarmed: bool = False
    ticks: int = 1500
    profile: bool = False


@dataclass
class Result:
    widths: list[int]  # D13 pulse widths [cycles], one per step
    tlm: list[Message]
    prof: dict[int, int]

    @property
    def mean(self) -> float:
        return sum(self.widths) / len(self.widths)

    @property
    def worst(self) -> int:
        return max(self.widths)


class BenchError(RuntimeError):
    pass


def measure(elf: Path, run: Run) -> Result:
    """Boot the ELF, set the modes, arm (unless disarmed), start the circle and time the steps."""
    sim = SimAVR(elf)
    dec = DEFAULT.decoder()
    seq = itertools.count()

    def send(name: str, **f: int) -> None:
        sim.uart_write(DEFAULT.encode_frame(name, next(seq) & 0xFF, **f))

    sim.run(TICK * 5)
    dec.feed(sim.uart_read())
    send(
        "SET_MODE",
        controller=int(DEFAULT.enums["ControllerMode"][run.controller.upper()]),
        inner=int(DEFAULT.enums["InnerLoopMode"][run.inner.upper()]),
    )
    sim.run(TICK)
    if not run.disarmed:
        send("ARM")
        sim.run(TICK)
    # r = 500 mm at 200 mm/s, endless, counter-clockwise: the simulator benchmark's circle
    circle = Scenario("circle", laps=0, offset_y_m=run.offset_y_mm / 1000)
    send("START_TRAJECTORY", **circle.start_fields())
    sim.quad_config(0, "D2", "D4")
    sim.quad_config(1, "D3", "D7")
    sim.run(TICK)
    sim.watch_pin("B5")
    sim.edges()
    if run.profile:
        sim.profile_start("PORTB", 1 << 5)
    v = [0.0, 0.0]
    alpha = 1 - math.exp(-0.02 / TAU_S)
    tlm: list[Message] = []
    for _ in range(run.ticks):
        d = (duty(sim, "OCR0A", 7, 0), duty(sim, "OCR0B", 5, 2))
        for i in (0, 1):
            v[i] += alpha * (wheel_target(d[i]) - v[i])
            sim.quad_rate(i, v[i] / (math.pi * WHEEL_MM) * EDGES_PER_REV)
        sim.run(TICK)
        tlm += [m for m in dec.feed(sim.uart_read()) if m.name == "TELEMETRY"]
    edges = sim.edges()
    widths = [b[0] - a[0] for a, b in itertools.pairwise(edges) if a[1] == 1 and b[1] == 0]
    if not widths or (len(widths) < 1000 and run.ticks >= 1000):
        raise BenchError(f"only {len(widths)} steps timed")
    # The run measured what it says, or nothing: a firmware from another schema (or one that
    # refused a command) would otherwise be timed idle, and the figures would look good.
    if len(tlm) < len(widths) // 2:
        raise BenchError(f"only {len(tlm)} TELEMETRY frames for {len(widths)} steps")
    want = {
        "state": "DISARMED" if run.disarmed else "ARMED",
        "controller": run.controller.upper(),
        "inner": run.inner.upper(),
        "traj_kind": "CIRCLE",
        "traj_state": "RUNNING",
    }
    if run.disarmed:
        want.pop("traj_kind")
        want.pop("traj_state")
    got = {k: getattr(tlm[-1][k], "name", tlm[-1][k]) for k in want}
    if got != want:
        raise BenchError(f"the firmware is not in the benchmarked state: {got}, want {want}")
    return Result(widths, tlm, sim.profile() if run.profile else {})


def all_modes(elf: Path, ticks: int) -> int:
    """Every controller and inner mode, on the path and from the paper's 0.22 m offset."""
    print(f"firmware: {elf}; circle r=500 mm v=200 mm/s, armed, {ticks} ticks each")
    print(f"{'controller / inner':<20} {'start':<12} {'mean':>8} {'worst':>8}  [cycles]")
    worst: tuple[int, str] = (0, "")
    for controller, inner, offset in itertools.product(
        ("pid", "flc", "hybrid"), ("pi", "motor_flc"), (0, -220)
    ):
        r = measure(elf, Run(controller, inner, offset, ticks=ticks))
        start = "on the path" if offset == 0 else f"{offset} mm"
        print(f"{controller + ' / ' + inner:<20} {start:<12} {r.mean:>8.0f} {r.worst:>8}")
        worst = max(worst, (r.worst, f"{controller} / {inner}, {start}"))
    print(f"worst over all modes: {worst[0]} cycles = {worst[0] / 16:.1f} us ({worst[1]})")
    flash, ram = avr_size(elf)
    print(f"flash {flash} B (budget 16384), static RAM {ram} B (budget 1024)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", default="build/firmware/firmware.elf")
    ap.add_argument("--ticks", type=int, default=1500)
    ap.add_argument(
        "--disarmed",
        action="store_true",
        help="never ARM: the step is odometry, the idle reference and telemetry only",
    )
    ap.add_argument("--controller", choices=("pid", "flc", "hybrid"), default="hybrid")
    ap.add_argument("--inner", choices=("pi", "motor_flc"), default="pi", help="inner loop")
    ap.add_argument(
        "--offset-y-mm",
        type=int,
        default=0,
        help="start off the path (the paper's run: -220, a 0.22 m initial cross-track error)",
    )
    ap.add_argument(
        "--profile",
        type=int,
        metavar="N",
        default=0,
        help="also print the N functions that take most of the step's cycles (flat profile)",
    )
    ap.add_argument(
        "--all-modes",
        action="store_true",
        help="time every controller / inner mode, on the path and from -220 mm (12 runs)",
    )
    args = ap.parse_args(argv)
    elf = Path(args.elf)
    try:
        if args.all_modes:
            return all_modes(elf, args.ticks)
        run = Run(
            args.controller,
            args.inner,
            args.offset_y_mm,
            args.disarmed,
            args.ticks,
            args.profile > 0,
        )
        r = measure(elf, run)
    except BenchError as exc:
        print(exc, file=sys.stderr)
        return 1
    mean, worst, tlm = r.mean, r.worst, r.tlm
    flash, ram = avr_size(elf)
    last = tlm[-1]
    print(f"firmware: {elf}")
    what = (
        "disarmed: no ARM"
        if args.disarmed
        else f"{args.controller} / {args.inner}, circle r=500 mm v=200 mm/s, armed"
    )
    print(f"steps timed: {len(r.widths)} ({what})")
    print(
        f"step time: mean {mean:.0f} cycles = {mean / 16:.1f} us; "
        f"worst {worst} cycles = {worst / 16:.1f} us (target <= 250 us)"
    )
    err = [math.hypot(m["e_x_mm"], m["e_y_mm"]) for m in tlm[len(tlm) // 2 :]]
    print(
        f"telemetry exec_us {last['exec_us']}, exec_max_us {last['exec_max_us']}; "
        f"state {last['state'].name if hasattr(last['state'], 'name') else last['state']}; "
        f"mean |e| (2nd half) {sum(err) / len(err):.1f} mm; frames {len(tlm)}"
    )
    print(f"flash {flash} B (budget 16384), static RAM {ram} B (budget 1024)")
    load, load_max = 100 * mean / TICK, 100 * worst / TICK
    print(f"CPU load of the step at 50 Hz: {load:.2f} % (worst {load_max:.2f} %)")
    if args.profile:
        print_profile(elf, r.prof, len(r.widths), args.profile)
    return 0


def functions(elf: Path) -> list[tuple[int, int, str]]:
    """(start, size, demangled name) of the ELF's code symbols, by address."""
    out = subprocess.run(
        ["avr-nm", "-C", "-S", "--size-sort", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "TtWw":
            syms.append((int(parts[0], 16), int(parts[1], 16), parts[3]))
    return sorted(syms)


def print_profile(elf: Path, prof: dict[int, int], steps: int, top: int) -> None:
    """Flat profile: cycles a step per function (self time; inlined code counts to its caller)."""
    syms = functions(elf)
    per: dict[str, int] = {}
    for pc, cycles in prof.items():
        name = next((n for a, z, n in syms if a <= pc < a + z), f"?{pc:#06x}")
        per[name] = per.get(name, 0) + cycles
    total = sum(per.values())
    print(f"profile (self cycles a step, {steps} steps): total {total / steps:.0f}")
    for name, cycles in sorted(per.items(), key=lambda kv: -kv[1])[:top]:
        print(f"  {cycles / steps:8.0f}  {100 * cycles / total:5.1f} %  {name[:100]}")


if __name__ == "__main__":
    sys.exit(main())

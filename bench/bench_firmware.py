"""Tick timing of the real firmware in simavr: the controllers tracking a circle.

Arms the robot, starts a circle (r = 500 mm, v = 200 mm/s, counter-clockwise) and feeds both
encoders from a first-order motor model driven by the firmware's own PWM (read from OCR0A/B and
the direction pins every tick). Two figures are timed cycle-exactly from the pins the firmware
raises: the whole tick (D13, PB5: encoders, control, PWM, telemetry) and the actuation latency
(D11, PB3: encoder read to both PWM registers written). One pin is recorded per run, so each
figure comes from its own run of the same deterministic scenario. The free stack is the SRAM
between the end of .noinit and the deepest stack write (painted before boot). The telemetry
load is the bytes the UART sent per second, as a share of a 38,400-baud link.

Run: ``make bench-firmware``, or
``python bench/bench_firmware.py --elf build/firmware/firmware.elf`` (``--controller`` and
``--inner`` select the modes; ``--disarmed``: never ARM, the tick is then odometry, the idle
reference and telemetry; ``--profile N``: the N functions that take most of the tick;
``--profile-window latency``: the profile counts the encoder read -> PWM window instead of the
tick; ``--profile-by file``: per source file, from the ELF's line table (build one with
``make firmware-elf FW_BUILD=build/firmware-g FW_DEFS=-g``: the same code, with line info);
``--all-modes``: every controller and inner mode, on the path and from -220 mm, and the worst;
``--json``: a JSON object of the figures as the last line).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from fuzzydrive.experiment.runner import CONTROLLERS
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


def ram_end(elf: Path) -> int:
    """First SRAM address past .data, .bss and .noinit (where the free stack space starts)."""
    out = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    ends = [int(ln.split()[0], 16) & 0xFFFF for ln in out.splitlines() if ln.endswith(" _end")]
    if not ends:
        raise BenchError("no _end symbol in the ELF")
    return ends[0]


RAM_TOP = 0x8FF  # the ATmega328P's last SRAM byte (the stack starts here)
PAINT = 0xA5


@dataclass(frozen=True)
class Run:
    controller: str = "hybrid"
    inner: str = "pi"
    offset_y_mm: int = 0
    disarmed: bool = False
    ticks: int = 1500
    profile: bool = False
    pin: str = "B5"  # B5: the whole tick; B3: encoder read -> PWM written
    profile_pin: str = "B5"  # the window the profile counts (the same two pins)


@dataclass
class Result:
    widths: list[int]  # pulse widths of the pin [cycles], one per tick
    tlm: list[Message]
    diag: list[Message]
    prof: dict[int, int]
    stack_free: int  # bytes never written between the end of .noinit and the stack
    uart_bytes_s: float  # bytes the UART sent per second of simulated time

    @property
    def mean(self) -> float:
        return sum(self.widths) / len(self.widths)

    @property
    def worst(self) -> int:
        return max(self.widths)


class BenchError(RuntimeError):
    pass


def measure(elf: Path, run: Run) -> Result:
    """Boot the ELF, set the modes, arm (unless disarmed), start the circle and time the ticks."""
    sim = SimAVR(elf)
    end = ram_end(elf)
    for addr in range(end, RAM_TOP - 16):  # below what the reset code itself uses
        sim.write(addr, PAINT)
    dec = DEFAULT.decoder()
    seq = itertools.count()

    def send(name: str, **f: int) -> None:
        sim.uart_write(DEFAULT.encode_frame(name, next(seq) & 0xFF, **f))

    sim.run(TICK * 5)
    dec.feed(sim.uart_read())
    # The benchmark is a host that stays silent during the run: the host timeout off.
    send("PARAM_SET", id=DEFAULT.schema.param("host_timeout").id, value=0)
    sim.run(TICK)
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
    sim.watch_pin(run.pin)
    sim.edges()
    dec.feed(sim.uart_read())
    if run.profile:
        sim.profile_start("PORTB", 1 << int(run.profile_pin[1:]))
    v = [0.0, 0.0]
    alpha = 1 - math.exp(-0.02 / TAU_S)
    msgs: list[Message] = []
    uart_bytes = 0
    for _ in range(run.ticks):
        d = (duty(sim, "OCR0A", 7, 0), duty(sim, "OCR0B", 5, 2))
        for i in (0, 1):
            v[i] += alpha * (wheel_target(d[i]) - v[i])
            sim.quad_rate(i, v[i] / (math.pi * WHEEL_MM) * EDGES_PER_REV)
        sim.run(TICK)
        data = sim.uart_read()
        uart_bytes += len(data)
        msgs += dec.feed(data)
    tlm = [m for m in msgs if m.name == "TELEMETRY"]
    diag = [m for m in msgs if m.name == "TELEMETRY_DIAG"]
    edges = sim.edges()
    widths = [b[0] - a[0] for a, b in itertools.pairwise(edges) if a[1] == 1 and b[1] == 0]
    if not widths or (len(widths) < 1000 and run.ticks >= 1000):
        raise BenchError(f"only {len(widths)} ticks timed")
    # The run measured what it says, or nothing: a firmware from another schema (or one that
    # refused a command) would otherwise be timed idle, and the figures would look good.
    if len(tlm) < len(widths) // 2 or not diag:
        raise BenchError(f"only {len(tlm)} TELEMETRY, {len(diag)} TELEMETRY_DIAG frames")
    want = {
        "state": "DISARMED" if run.disarmed else "ARMED",
        "traj_state": "RUNNING",
        "controller": run.controller.upper(),
        "inner": run.inner.upper(),
        "traj_kind": "CIRCLE",
    }
    if run.disarmed:
        for k in ("traj_kind", "traj_state"):
            want.pop(k)
    last = {**diag[-1].fields, **tlm[-1].fields}
    got = {k: getattr(last[k], "name", last[k]) for k in want}
    if got != want:
        raise BenchError(f"the firmware is not in the benchmarked state: {got}, want {want}")
    low = next((a for a in range(end, RAM_TOP) if sim.read(a) != PAINT), RAM_TOP)
    prof = sim.profile() if run.profile else {}
    return Result(widths, tlm, diag, prof, low - end, uart_bytes / (run.ticks / 50))


@dataclass(frozen=True)
class Figures:
    """Tick and latency of one scenario (two runs: one per timing pin)."""

    tick: Result
    latency: Result


def measure_both(elf: Path, run: Run) -> Figures:
    tick = measure(elf, run)
    lat = measure(elf, Run(**{**run.__dict__, "pin": "B3", "profile": False}))
    return Figures(tick, lat)


def us(cycles: float) -> float:
    return cycles / (F_CPU / 1_000_000)


def load_38400(bytes_s: float) -> float:
    return 100.0 * bytes_s * 10 / 38400


def figures_json(elf: Path, figs: list[Figures]) -> dict[str, object]:
    flash, ram = avr_size(elf)
    bytes_s = max(f.tick.uart_bytes_s for f in figs)
    return {
        "latency_worst_us": round(us(max(f.latency.worst for f in figs)), 1),
        "latency_mean_us": round(us(max(f.latency.mean for f in figs)), 1),
        "tick_worst_us": round(us(max(f.tick.worst for f in figs)), 1),
        "tick_mean_us": round(us(max(f.tick.mean for f in figs)), 1),
        "flash_bytes": flash,
        "ram_bytes": ram,
        "stack_free_bytes": min(min(f.tick.stack_free, f.latency.stack_free) for f in figs),
        "telemetry_bytes_per_s": round(bytes_s, 1),
        "telemetry_load_38400_percent": round(
            load_38400(max(f.tick.uart_bytes_s for f in figs)), 1
        ),
        "flash_budget_bytes": FLASH_BUDGET,
        "ram_budget_bytes": 1024,
        "modes": len(figs),
    }


FLASH_BUDGET = 18432


def all_modes(elf: Path, ticks: int, as_json: bool) -> int:
    """Every controller and inner mode, on the path and from the paper's 0.22 m offset."""
    print(f"firmware: {elf}; circle r=500 mm v=200 mm/s, armed, {ticks} ticks each")
    print(
        f"{'controller / inner':<20} {'start':<12} {'mean':>8} {'worst':>8} "
        f"{'lat mean':>9} {'lat worst':>9}  [cycles]"
    )
    worst: tuple[int, str] = (0, "")
    figs = []
    for controller, inner, offset in itertools.product(CONTROLLERS, ("pi", "motor_flc"), (0, -220)):
        f = measure_both(elf, Run(controller, inner, offset, ticks=ticks))
        figs.append(f)
        start = "on the path" if offset == 0 else f"{offset} mm"
        r, lat = f.tick, f.latency
        print(
            f"{controller + ' / ' + inner:<20} {start:<12} {r.mean:>8.0f} {r.worst:>8} "
            f"{lat.mean:>9.0f} {lat.worst:>9}"
        )
        worst = max(worst, (r.worst, f"{controller} / {inner}, {start}"))
    print(f"worst over all modes: {worst[0]} cycles = {us(worst[0]):.1f} us ({worst[1]})")
    lw = max(f.latency.worst for f in figs)
    print(f"actuation latency (encoder read -> PWM written), worst: {lw} cycles = {us(lw):.1f} us")
    flash, ram = avr_size(elf)
    print(f"flash {flash} B (budget {FLASH_BUDGET}), static RAM {ram} B (budget 1024)")
    out = figures_json(elf, figs)
    print(
        f"free stack {out['stack_free_bytes']} B; telemetry {out['telemetry_bytes_per_s']} B/s = "
        f"{out['telemetry_load_38400_percent']} % of 38,400 baud"
    )
    if as_json:
        print(json.dumps(out, sort_keys=True))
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
    ap.add_argument("--controller", choices=CONTROLLERS, default="hybrid")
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
        "--profile-window",
        choices=("tick", "latency"),
        default="tick",
        help="what --profile counts: the whole tick (D13) or encoder read -> PWM written (D11)",
    )
    ap.add_argument(
        "--profile-by",
        choices=("function", "file"),
        default="function",
        help="--profile per function, or per source file (needs an ELF built with -g)",
    )
    ap.add_argument(
        "--all-modes",
        action="store_true",
        help="time every controller / inner mode, on the path and from -220 mm (24 runs)",
    )
    ap.add_argument(
        "--json", action="store_true", help="print the figures as a JSON object, last line"
    )
    args = ap.parse_args(argv)
    elf = Path(args.elf)
    try:
        # the line table first: a missing one is reported before the runs, not after
        files = source_files(elf) if args.profile and args.profile_by == "file" else None
        if args.all_modes:
            return all_modes(elf, args.ticks, args.json)
        run = Run(
            args.controller,
            args.inner,
            args.offset_y_mm,
            args.disarmed,
            args.ticks,
            args.profile > 0,
            profile_pin="B3" if args.profile_window == "latency" else "B5",
        )
        f = measure_both(elf, run)
    except BenchError as exc:
        print(exc, file=sys.stderr)
        return 1
    r, lat = f.tick, f.latency
    flash, ram = avr_size(elf)
    print(f"firmware: {elf}")
    what = (
        "disarmed: no ARM"
        if args.disarmed
        else f"{args.controller} / {args.inner}, circle r=500 mm v=200 mm/s, armed"
    )
    print(f"ticks timed: {len(r.widths)} ({what})")
    print(
        f"tick time: mean {r.mean:.0f} cycles = {us(r.mean):.1f} us; "
        f"worst {r.worst} cycles = {us(r.worst):.1f} us (target <= 500 us)"
    )
    print(
        f"latency (encoder read -> PWM written): mean {lat.mean:.0f} cycles = "
        f"{us(lat.mean):.1f} us; worst {lat.worst} cycles = {us(lat.worst):.1f} us "
        "(target <= 300 us)"
    )
    err = [abs(m["e_y_mm"]) for m in r.tlm[len(r.tlm) // 2 :]]
    d = r.diag[-1]
    print(
        f"telemetry exec_us {d['exec_us']}, exec_max_us {d['exec_max_us']}; "
        f"state {getattr(r.tlm[-1]['state'], 'name', r.tlm[-1]['state'])}; "
        f"mean |e_y| (2nd half) {sum(err) / len(err):.1f} mm; frames {len(r.tlm)} + {len(r.diag)}"
    )
    print(f"flash {flash} B (budget {FLASH_BUDGET}), static RAM {ram} B (budget 1024)")
    print(
        f"free stack {r.stack_free} B; telemetry {r.uart_bytes_s:.0f} B/s = "
        f"{load_38400(r.uart_bytes_s):.1f} % of 38,400 baud"
    )
    load, load_max = 100 * r.mean / TICK, 100 * r.worst / TICK
    print(f"CPU load of the tick at 50 Hz: {load:.2f} % (worst {load_max:.2f} %)")
    if args.profile:
        print_profile(elf, r.prof, len(r.widths), args.profile, files)
    if args.json:
        print(json.dumps(figures_json(elf, [f]), sort_keys=True))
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


LINE_ENTRY = re.compile(r"^(\S+):\d+( \(discriminator \d+\))?$")  # avr-objdump -l: file:line


def source_files(elf: Path) -> dict[int, str]:
    """Instruction address -> the source file its line-table entry names (an ELF built with -g;
    instructions without one, libgcc's, are left out)."""
    out = subprocess.run(
        ["avr-objdump", "-d", "-l", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    files: dict[int, str] = {}
    cur = ""
    for line in out.splitlines():
        if line.endswith(">:"):  # a symbol starts: no line entry until the next one
            cur = ""
        elif m := LINE_ENTRY.match(line):
            cur = Path(m.group(1)).name
        elif cur and line.startswith(" ") and ":" in line:
            addr = line.split(":")[0].strip()
            if addr and all(ch in "0123456789abcdef" for ch in addr):
                files[int(addr, 16)] = cur
    if not files:
        raise BenchError(f"{elf} has no line table: build it with FW_DEFS=-g for --profile-by file")
    return files


def print_profile(
    elf: Path, prof: dict[int, int], steps: int, top: int, files: dict[int, str] | None = None
) -> None:
    """Flat profile: cycles a step per function (self time; inlined code counts to its caller),
    or per source file (inlined code counts to the file it comes from; code without line info,
    libgcc's multiplications and call prologues, under its function's name) when ``files`` is
    `source_files`' map."""
    syms = functions(elf)
    per: dict[str, int] = {}
    for pc, cycles in prof.items():
        name = (files or {}).get(pc) or next(
            (n for a, z, n in syms if a <= pc < a + z), f"?{pc:#06x}"
        )
        per[name] = per.get(name, 0) + cycles
    total = sum(per.values())
    print(f"profile (self cycles a step, {steps} steps): total {total / steps:.0f}")
    for name, cycles in sorted(per.items(), key=lambda kv: -kv[1])[:top]:
        print(f"  {cycles / steps:8.0f}  {100 * cycles / total:5.1f} %  {name[:100]}")


if __name__ == "__main__":
    sys.exit(main())
